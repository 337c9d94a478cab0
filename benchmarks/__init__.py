"""Speed measurements (scripts that print figures; importable so that tests can check their pure helpers)."""
