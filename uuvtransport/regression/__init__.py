"""The cable-tension regression suite: cases, figures, bounds."""
