"""Evaluate one (thumb, finger) design pair and print its metrics and terms."""

from hand_design.pair_terms import evaluate_pair
from hand_design.sampling import Sampling

ev = evaluate_pair(thumb=(0.21, 0.17, 0.13), finger=(0.19, 0.14, 0.12), settings=Sampling.paper())
print(f"thumb: W={ev.thumb.manipulability:.5f} volume={ev.thumb.volume:.4f} s={ev.thumb.sensitivity:.3f}")
for name, m in ev.fingers.items():
    print(f"{name:>6}: volume={m.volume:.4f} overlap={ev.terms.overlaps[name]:.5f}")
print(ev.terms.as_dict(), "feasible" if ev.terms.feasible else "infeasible")
