"""Bag reports, plots and reproduction of recorded runs."""
