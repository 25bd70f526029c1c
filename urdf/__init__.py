"""Bundled robot descriptions: ``NAME.urdf`` with its spec ``NAME.toml`` beside it."""
