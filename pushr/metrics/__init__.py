"""Metrics computed from executed trials (tracking quality now; trial success and makespan with the blocks)."""
