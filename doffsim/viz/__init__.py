"""Pictures people would rather look at than read: Rerun recordings, frames, videos, plots."""
