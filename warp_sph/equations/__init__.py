"""The physical terms of the SPH equations, one module per equation (SPEC.md section 2)."""
