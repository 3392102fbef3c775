"""The Python quick start: parameters, a run, a batch, a stepper.

    pip install ./python
    python examples/python/quickstart.py
"""

import numpy as np

import wheelbot

# The paper's vertical jump on a floor with more grip and a softer impact.
p = wheelbot.Params(mu=0.6, e_n=0.3)
res = wheelbot.simulate(p, reference="vertical-jump", t_end=8.0)
s = res.summary
print(f"{p}: lift-off {s['liftoff_time']:.4f} s, first apex {s['apex_body_lengths']:.3f} body "
      f"lengths, {s['jumps']} jumps, highest y {res['y'].max():.4f} m")

# 200 friction coefficients in parallel (the GIL released).
b = wheelbot.batch({"mu": np.linspace(0.1, 1.0, 200)}, reference="vertical-jump")
i = int(np.nanargmax(b["max_apex_body_lengths"]))
print(f"batch of 200: highest apex {b['max_apex_body_lengths'][i]:.3f} body lengths at "
      f"mu = {np.linspace(0.1, 1.0, 200)[i]:.3f}")

# A stepper driven from Python: psi_dot_ref every 10 ms.
sim = wheelbot.Sim(p, dt=0.01)
while sim.liftoff_time is None and sim.time < 6.0:
    t = sim.time
    sim.step(-2.0 * t if t < 5.0 else (-40.0 if t < 5.2 else 200.0))
print(f"Sim: lift-off at {sim.liftoff_time:.4f} s, events of the last step {sim.events}")
