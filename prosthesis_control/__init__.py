"""prosthesis_control."""
