"""MuJoCo simulation of the iiwa14 and its kitchen."""
