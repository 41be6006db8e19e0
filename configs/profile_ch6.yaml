# Chapter 6 identification experiment: a slow triangular heating voltage whose
# peaks decay from 2.35 V to 1.47 V, each triangle returning to 0 V, slopes
# +-5.88e-3 V/s, on the chapter 6 wire (preset ch6, 22 °C, pretension 2.75 N).
# The displacement-voltage plot shows the major loop and the nested minor loops
# (smarig plot RUN_DIR).
#
# Then, from 3903 s, inner reversals: one rise to 2.35 V and reversals between
# 1.47 V and 1.88-2.17 V without returning to 0 V, where small voltage changes
# give large displacement changes and the increase stage appears (cooling
# from a peak between the model's T_minors and T_minorf), then back to 0 V.
#
# Two choices, explained in docs/recipes.md:
# - six full triangles at that slope last about 3900 s, not the digest's
#   "about 1000 s" (the two figures cannot both hold);
# - the measurement pulse is off: the ch6 wire's Mf (22 °C) equals the
#   ambient, so the pulse's ~3 K of idle heating would keep about half of the
#   wire austenitic at 0 V and no loop would close. Resistance is then only
#   read when a sample falls in the PWM on-time.
mode: profile
description: Chapter 6 decaying triangles, 2.35 V to 1.47 V peaks, 5.88e-3 V/s, then inner reversals
duration_s: 5710

rig:
  wires:
    - name: ch6
      preset: ch6
  ambient_c: 22
  pulse: false

controller:
  start_s: 5
  segments:
    - kind: triangles
      peaks: [2.35, 2.174, 1.998, 1.822, 1.646, 1.47]
      trough: 0.0
      slope_per_s: 0.00588
    # inner reversals (1790 s): partial loops peaking between 1.47 and 1.88 V from
    # troughs above 0 V, one reversal inside a cooling branch (0.2 -> 0.6 -> 0 V)
    - {kind: ramp, to: 1.47, slope_per_s: 0.00588}
    - {kind: ramp, to: 0.15, slope_per_s: 0.00588}
    - {kind: ramp, to: 1.646, slope_per_s: 0.00588}
    - {kind: ramp, to: 0.2, slope_per_s: 0.00588}
    - {kind: ramp, to: 0.6, slope_per_s: 0.00588}
    - {kind: ramp, to: 0.0, slope_per_s: 0.00588}
    - {kind: ramp, to: 1.88, slope_per_s: 0.00588}
    - {kind: ramp, to: 0.15, slope_per_s: 0.00588}
    - {kind: ramp, to: 0.0, slope_per_s: 0.00588}

interlocks:
  max_full_power_s: 15
