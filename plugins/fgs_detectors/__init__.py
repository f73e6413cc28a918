"""First-party detectors: instance masks for frames that came without them (``detector=...``)
and the labellers that name class-agnostic instances (``labeller=...``)."""
