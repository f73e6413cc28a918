"""fgs_viewer: a browser 3D viewer (viser) of a run's scene, forecast candidates, grasp and planned motion, with human selection."""
