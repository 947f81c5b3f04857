"""Reserved for later issues."""
