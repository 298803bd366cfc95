"""The live session: a fixed-rate loop over input sources, its event log, and replay."""
