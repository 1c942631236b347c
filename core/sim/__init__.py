"""MuJoCo scenes and robot models."""
