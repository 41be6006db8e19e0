# PRFC, phase resistance feedback control (thesis chapter 4), two wires in series.
# Each wire heats at 5 V until its resistance falls to R_af, is then held at
# R_ms by the resistance PI while the other heats, and is released the moment
# the other reaches R_af: it extends without the cooling latency T_cd.
#   smarig run prfc --port sim:// --recipe configs/prfc.yaml
# The wire constants (heating time, phase resistances, first hold duty) come from
# the rig fragment made by `smarig commission` (here the simulated wires':
# bash scripts/commission-sim.sh). On a real rig: commission your wires
# (docs/operating.md) and point the include at your fragment; --port changes.
mode: prfc
description: PRFC of SMA1 and SMA2, five cycles each (thesis section 4)
duration_s: 1500
include: rigs/sim-sma.yaml

rig:
  wires:
    - {name: sma1, preset: sma1, r_shunt_ohm: 1.1}
    - {name: sma2, preset: sma2, r_shunt_ohm: 1.1}
  sample_rate_hz: 20
  pulse: true
  watchdog_ms: 300
  ambient_c: 24

filter: {order: 3, cutoff_hz: 2.0}

interlocks:
  max_full_power_s: 15

controller:
  cycles: 5
  heating:
    volts: 5.0
    max_heat_s: 10      # safety: a wire not at R_af after 10 s of heating is cut
    # Heating time (thesis: "5 V for its heating time, until R_af"): heating also ends
    # after this long once the wire contracts. heat_s_per_wire comes from the rig
    # fragment (each wire's commissioned heat_s); set it here to override.
    min_heat_s: 0.5
    smoothed_end: true  # R_af tested on R smoothed 0.25 s: one noisy frame no longer ends heating early
  hold:
    mode: balance       # PI catch, then the learned balance duty as a constant (docs/prfc.md)
    kp: 4000            # PWM counts per ohm (thesis), catch loop
    ki: 200             # PWM counts per (ohm s), tuned on sim:// (docs/prfc.md)
    kd: 0
    max_duty: 60        # hard cap of the hold duty, counts
    learn_s: 10         # catch window the balance duty is learned from, s
    ceiling_factor: 1.1 # (mode catch only)
    keep_factor: 1.02   # keep duty over the balance duty: the wire sits just warmer than its front
    # Balance duties before a wire's first hold (first_duty_per_wire, counts) come
    # from the rig fragment (each wire's commissioned hold_duty, checked there in a
    # 60 s hold); without one the first hold's catch learns them.
    dither: true        # hold duty dithered between counts to its fractional mean
    ramp_ohm_s: 0.001   # the hold reference approaches R_ms from below, ohm/s
    warm_start: true
    update_s: 0         # commanded hold duty changes every frame
  hysteresis_ohm: 0.002
  settle_timeout_s: 40
  martensite_fraction: 0.9   # R recovered 90 % of the way back to R_mf ...
  flat_s: 5                  # ... and the displacement flat within flat_mm over flat_s
  flat_mm: 0.01
  min_cool_s: 5
  max_cool_s: 90
  start_s: 2
  final_hold_s: 2
