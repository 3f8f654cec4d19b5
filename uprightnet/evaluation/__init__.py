"""Evaluation: predict on a set (write per-image predictions), then score them."""
