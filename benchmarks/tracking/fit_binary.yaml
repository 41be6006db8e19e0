# Fit input 1 of benchmarks/tracking_floors.py: SMA1 of the two-wire rig, 5 V for 5 s
# (configs/binary.yaml on the rig the tracking runs use; SMA2 stays off).
mode: binary
description: SMA1 binary heating 5 V 5 s on the SMA1+SMA2 rig (fit input)
duration_s: 150
rig:
  wires:
    - {name: sma1, preset: sma1, r_shunt_ohm: 1.1}
    - {name: sma2, preset: sma2, r_shunt_ohm: 1.1}
  sample_rate_hz: 20
  ambient_c: 24
controller: {heat_start_s: 5, heat_s: 5, volts: 5.0, wires: [sma1]}
filter: {order: 3, cutoff_hz: 2.0}
interlocks: {max_full_power_s: 15}
