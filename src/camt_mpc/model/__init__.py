"""The model: vehicle and road parameters (Table 1, (52)), the nonlinear CAMT plant (2)-(3),
the exact polytopic LPV tracking-error model (5)-(11) with its parameter box and scheduling,
and drive cycles as references."""
