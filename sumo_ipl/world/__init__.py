"""The world: the SUMO adapter (the only module that talks to SUMO), scenarios, geometry, tracks, and the
state vocabulary (intentions, robot actions, observations) that every floor above shares."""
