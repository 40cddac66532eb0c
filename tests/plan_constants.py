"""Constants shared by the footstep-plan tests: Talos reduced's sole
rectangle (robots/talos_reduced.toml, ``[sole_rectangle]``, in [m]) and a
plan timing (in [s])."""

SOLE_X = (-0.1134, 0.1003)
SOLE_Y = (-0.0672, 0.0672)
TIMES = dict(single_support=0.8, double_support=0.3,
             initial_double_support=1.0, final_double_support=0.7)
