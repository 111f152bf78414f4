"""POS refinement from tie points: shared pose-correction model and the solvers."""

# What sets the refined block's rotation and scale, which no tie point sees (no import cost here:
# the CLI builds its parser from this).
DATUMS = ("gnss", "solver")
DATUM_HELP = ("block rotation and scale: 'gnss' (default) gives the refined block those of the GNSS "
              "positions, 'solver' keeps what the solver left (ties cannot see them)")
