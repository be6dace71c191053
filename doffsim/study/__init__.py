"""The study: unassisted against robot-assisted doffing, for simulated subjects and items."""
