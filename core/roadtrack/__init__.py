"""The RoadTrack stopped-vehicle benchmark: its files and its scoring protocol."""
