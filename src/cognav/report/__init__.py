"""Pictures and reports: top-down maps, first-person frames."""
