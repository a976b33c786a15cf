"""The design review: every verdict the project can give on one design (docs/review.md)."""
