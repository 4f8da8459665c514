"""Global planning: CL-CBS for car-like pushers, the plan file and its checker."""
