# Traditional displacement PI (thesis eq. 5-1): one loop drives SMA1 and SMA2 with
# the same duty, as one 280 mm wire. The baseline of configs/prdfc_square.yaml:
# square wave 0.2 to 1.2 mm, 80 s period (40 s low, then 40 s high), 3 cycles (the thesis's suggested next test), same gains.
#   smarig run displacement --port sim:// --recipe configs/displacement_square.yaml
mode: displacement
description: displacement PI, square wave 0.2 to 1.2 mm, 80 s period (40 s low, then 40 s high), 3 cycles (the thesis's suggested next test)
duration_s: 420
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
  reference: {kind: square, level_mm: 1.2, low_mm: 0.2, first: low, start_s: 5, period_s: 80, cycles: 3, duty: 0.5}   # 0.2 <-> 1.2 mm, 3 periods, each low then high: the final fall is from 1.2 mm
  gains: {kp: 1000, ki: 300, kd: 0}   # counts/mm (thesis Kp), counts/(mm s) tuned on sim://
  cool_s: 160
