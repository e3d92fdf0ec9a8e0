"""nanopos_estimator: online parameter estimation (algebraic estimator, RLS family)."""
