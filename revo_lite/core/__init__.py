"""Layer 0: what every layer uses (input checks, run-directory files)."""
