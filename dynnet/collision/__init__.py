"""Collision detection (section 2.2): the detector protocol, the built-in detectors, their
geometry."""
