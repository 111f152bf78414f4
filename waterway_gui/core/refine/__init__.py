"""POS refinement from tie points: shared pose-correction model and the solvers."""
