"""Readers of particle data that does not come from a pyetc engine run."""
