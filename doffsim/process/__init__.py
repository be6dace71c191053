"""Demonstration processing: what each manipulation phase tells the planners (thesis ch. 5)."""
