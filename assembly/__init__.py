"""kitpipe.assembly."""
