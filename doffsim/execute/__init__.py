"""A plan in the full simulation: contacts, ties, 2 ms steps, and its safety near the person."""
