"""The five-line example of the README: load a shipped scenario, build it, simulate the
paper's controller, print a metric, plot (python examples/quickstart.py)."""

import camt_mpc as cm

cfg = cm.load_scenario("scenario1")            # or a TOML file; cm.scenarios() lists names
res = cm.simulate(cm.build(cfg), "proposed")   # cm.controllers() lists the controller names
print(f"rms wheel-speed error {res.metrics()['rms_wheel_speed_err']:.4g} rad/s")
res.plot().savefig("scenario1_proposed.png")   # states, estimate and input (also .to_pandas())
