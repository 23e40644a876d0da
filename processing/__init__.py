"""Processing provider and algorithms of the ThreeLine plugin."""
