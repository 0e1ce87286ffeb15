"""prosthesis_sim."""
