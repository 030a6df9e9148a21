"""Command-line interface (typer). Orchestrates only: every computation lives in a lower layer."""
