"""imitation layer."""
