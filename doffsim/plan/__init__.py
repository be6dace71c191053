"""Robot-assisted doffing plans, their scores and their files."""
