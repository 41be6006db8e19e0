# Traditional displacement PI (thesis eq. 5-1): one loop drives SMA1 and SMA2 with
# the same duty, as one 280 mm wire. The baseline of configs/prdfc_step.yaml:
# step to 1.4 mm for 60 s (thesis chapter 5), same gains.
#   smarig run displacement --port sim:// --recipe configs/displacement_step.yaml
mode: displacement
description: displacement PI, step to 1.4 mm for 60 s (thesis chapter 5)
duration_s: 200
include: rigs/phase_resistances.yaml   # only for the stroke warning of smarig validate

rig:
  wires:
    - {name: sma1, preset: sma1, r_shunt_ohm: 1.1}
    - {name: sma2, preset: sma2, r_shunt_ohm: 1.1}
  sample_rate_hz: 20
  ambient_c: 24

filter: {order: 3, cutoff_hz: 2.0}
interlocks: {max_full_power_s: 15}

controller:
  reference: {kind: step, level_mm: 1.4, start_s: 5, duration_s: 60}   # the thesis step to 1.4 mm
  gains: {kp: 1000, ki: 300, kd: 0}   # counts/mm (thesis Kp), counts/(mm s) tuned on sim://
  cool_s: 100
