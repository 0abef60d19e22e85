"""Readers: files a CAD user has -> the pieces of a validated model, in SI units."""
