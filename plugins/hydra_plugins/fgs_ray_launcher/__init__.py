"""forecast-gs's Hydra launcher for Ray: ``hydra/launcher=fgs_ray`` (see ``ray_launcher``).

It lives in Hydra's ``hydra_plugins`` namespace because Hydra instantiates launchers only from
there; it imports nothing heavy (Ray is imported when a sweep is launched)."""
