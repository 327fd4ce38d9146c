"""kitpipe.pipeline."""
