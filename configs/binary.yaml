# Binary (on-off) heating of SMA1, thesis chapter 3: 5 V for 5 s from t = 5 s,
# then free cooling. On sim:// the wire is simulated with preset sma1 at 24 °C.
#   smarig run binary --port sim:// --recipe configs/binary.yaml
mode: binary
description: SMA1 binary heating, 5 V for 5 s (thesis table 3, cycle row SMA1)
duration_s: 90   # the cooling stroke ends ~59 s; smarig analyze needs 5 s of flat tail after it

rig:
  wires:
    - name: sma1
      preset: sma1
      r_shunt_ohm: 1.1
  sample_rate_hz: 20
  pulse: true
  watchdog_ms: 300

controller:
  heat_start_s: 5
  heat_s: 5
  volts: 5.0

filter:
  order: 3
  cutoff_hz: 2.0

interlocks:
  max_full_power_s: 15
