"""Safety: lint every motion, a streaming governor, safe transitions, clean recordings."""
