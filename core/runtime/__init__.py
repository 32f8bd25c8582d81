"""The runtime: stages, plugin loading, run configs, the event log, the manifest and the runner."""
