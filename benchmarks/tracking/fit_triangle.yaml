# Fit input 2 of benchmarks/tracking_floors.py: SMA1 of the two-wire rig, slow heating
# voltage triangles, the first through the whole transformation, the next two peaking
# inside it (minor loops), each back to 0 V and held there 60 s so that every loop
# closes in martensite; SMA2 stays off.
mode: profile
description: SMA1 voltage triangles 1.3/1.15/1.05 V peaks at 0.02 V/s (fit input)
duration_s: 540
rig:
  wires:
    - {name: sma1, preset: sma1, r_shunt_ohm: 1.1}
    - {name: sma2, preset: sma2, r_shunt_ohm: 1.1}
  sample_rate_hz: 20
  ambient_c: 24
controller:
  start_s: 5
  wires: [sma1]
  segments:
    - {kind: triangles, peaks: [1.3], trough: 0.0, slope_per_s: 0.02}
    - {kind: hold, value: 0.0, duration_s: 60}
    - {kind: triangles, peaks: [1.15], trough: 0.0, slope_per_s: 0.02}
    - {kind: hold, value: 0.0, duration_s: 60}
    - {kind: triangles, peaks: [1.05], trough: 0.0, slope_per_s: 0.02}
filter: {order: 3, cutoff_hz: 2.0}
interlocks: {max_full_power_s: 15}
