"""One folder per hand with its README, shipped in the package as grasp.resources.hands."""
