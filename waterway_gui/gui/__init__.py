"""Qt desktop application of Waterway Inspector (calls the core; the core never calls it)."""
