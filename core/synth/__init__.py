"""The synthetic world: a known camera over a textured road, vehicles as shaded 3D boxes on
scripted ground trajectories, and the exact truth of every stage. The test bench of every
stage after the source."""
