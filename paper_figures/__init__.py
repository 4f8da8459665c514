"""Regenerates the tables and figures of the PuSHR paper from the results store."""
