"""swa package."""
