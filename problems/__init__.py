"""Bundled problem files (and studies/), shipped in the package as grasp.resources.problems."""
