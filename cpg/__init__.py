"""cpg package."""
