"""Simulated execution: plants (the robots' physics) and the executor that runs controllers against them."""
