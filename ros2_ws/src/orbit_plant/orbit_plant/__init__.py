"""J2-perturbed orbit plant for the servicer and the target (issue 3)."""
