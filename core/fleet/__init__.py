"""Many cameras at once on Ray: the fleet file, each camera's run as an actor, progress."""
