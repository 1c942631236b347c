"""Experiments: a config dataclass in, a typed result out, with an optional progress callback."""
