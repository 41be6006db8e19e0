recorded_by: 'smarig at commit 7940fb0 (before the per-frame processor), the first
  800 rows of: smarig run prdfc --port sim://?seed=5 --duration 200'
port: sim://?seed=5&wires=sma1,sma2&ambient=24
duration_s: 200.0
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
    reference:
      kind: step
      level_mm: 1.4
      start_s: 5
      duration_s: 60
    gains:
      kp: 1000
      ki: 300
      kd: 0
    order:
    - sma1
    - sma2
    margin_mm: 0.05
    handover_s: 2
    hold:
      kp: 4000
      ki: 200
      max_duty: 60
      learn_s: 10
      ceiling_factor: 1.1
      ramp_ohm_s: 0.001
    hold_start_duty:
      sma1: 22
    cool_s: 100
  mode: prdfc
  description: PRDFC, step to 1.4 mm for 60 s (thesis chapter 5)
  duration_s: 200.0
  rig:
    wires:
    - name: sma1
      preset: sma1
      r_shunt_ohm: 1.1
    - name: sma2
      preset: sma2
      r_shunt_ohm: 1.1
    sample_rate_hz: 20
    ambient_c: 24
  filter:
    order: 3
    cutoff_hz: 2.0
  interlocks:
    max_full_power_s: 15
