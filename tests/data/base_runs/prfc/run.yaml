recorded_by: 'smarig at commit 7940fb0 (before the per-frame processor), the first
  1000 rows of: smarig run prfc --port sim://?seed=5 --duration 300'
port: sim://?seed=5&wires=sma1,sma2&ambient=24
duration_s: 300.0
wires:
- sma1
- sma2
recipe:
  controller:
    phase_resistances:
      sma1:
        r_mf_ohm: 1.51417
        r_as_ohm: 1.5334
        r_af_ohm: 1.47526
        r_ms_ohm: 1.46886
        stroke_mm: 0.8749
      sma2:
        r_mf_ohm: 1.4131
        r_as_ohm: 1.44653
        r_af_ohm: 1.39161
        r_ms_ohm: 1.35896
        stroke_mm: 0.7263
    cycles: 5
    heating:
      volts: 5.0
      max_heat_s: 10
      heat_s_per_wire:
        sma1: 5
        sma2: 3
      min_heat_s: 0.5
      smoothed_end: true
    hold:
      mode: balance
      kp: 4000
      ki: 200
      kd: 0
      max_duty: 60
      learn_s: 10
      ceiling_factor: 1.1
      keep_factor: 1.02
      first_duty_per_wire:
        sma1: 23.0
        sma2: 12.4
      dither: true
      ramp_ohm_s: 0.001
      warm_start: true
      update_s: 0
    hysteresis_ohm: 0.002
    settle_timeout_s: 40
    martensite_fraction: 0.9
    flat_s: 5
    flat_mm: 0.01
    min_cool_s: 5
    max_cool_s: 90
    start_s: 2
    final_hold_s: 2
  mode: prfc
  description: PRFC of SMA1 and SMA2, five cycles each (thesis section 4)
  duration_s: 300.0
  rig:
    wires:
    - name: sma1
      preset: sma1
      r_shunt_ohm: 1.1
    - name: sma2
      preset: sma2
      r_shunt_ohm: 1.1
    sample_rate_hz: 20
    pulse: true
    watchdog_ms: 300
    ambient_c: 24
  filter:
    order: 3
    cutoff_hz: 2.0
  interlocks:
    max_full_power_s: 15
