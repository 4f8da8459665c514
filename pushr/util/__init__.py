"""Plumbing with no robotics in it, used by every layer: errors with exit codes, atomic files, strict YAML,
progress lines, Ctrl-C/SIGTERM handling and worker pools (docs/architecture.md)."""
