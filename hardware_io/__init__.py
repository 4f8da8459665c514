"""The lab: motion-capture clients, the VESC motor-controller protocol, the onboard
robot loop, the lab experiment runner, and a fake lab for tests."""
