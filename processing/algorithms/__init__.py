"""ThreeLine Processing algorithms (one module per algorithm id)."""
