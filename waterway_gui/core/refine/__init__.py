"""POS refinement from tie points: shared pose-correction model and the solvers."""

# The refinement methods (``refine.run.refine_survey``): the EKF with RTS smoothing (default),
# the forward EKF alone, the bundle adjustment baseline, or the POS as given.
METHODS = ("ekf-rts", "ekf", "ba", "none")

# What sets the refined block's rotation and scale, which no tie point sees (no import cost here:
# the CLI builds its parser from this).
DATUMS = ("gnss", "solver")
DATUM_HELP = ("block rotation and scale: 'gnss' (default) gives the refined block those of the GNSS "
              "positions, 'solver' keeps what the solver left (ties cannot see them)")
