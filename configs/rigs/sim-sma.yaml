# Rig fragment produced by `smarig commission` (docs/operating.md, "Commissioning")
# on sim://?wires=sma1,sma2&ambient=24: measured on that rig, not typed by hand. A recipe uses it
# with `include: <this file>`; each wire's section fills the recipe's per-wire keys
# (heating time, phase resistances, hold duty) that the recipe does not set itself.
# Re-run the command to update a wire; the other wires' sections are kept.
# These are SIMULATED wires' values (a rehearsal rig), not constants of any real
# wire: commission your own rig and include that fragment instead.
commissioned:
  sma1:
    heat_s: 5.0
    phase_resistances:
      r_mf_ohm: 1.51412
      r_as_ohm: 1.53406
      r_af_ohm: 1.47525
      r_ms_ohm: 1.46894
      stroke_mm: 0.8749
    hold_duty: 23.23
    provenance:
      date: '2026-12-18T06:32:19Z'
      port: sim://?wires=sma1,sma2&ambient=24
      firmware: smarig-sim 0.1.0
      smarig_version: 0.1.0
      ambient_c: 24.0
      runs:
        pulses:
        - '2 s: runs/commission-sim-sma/sma1/pulse-02.0s'
        - '4 s: runs/commission-sim-sma/sma1/pulse-04.0s'
        - '4.5 s: runs/commission-sim-sma/sma1/pulse-04.5s'
        - '5 s: runs/commission-sim-sma/sma1/pulse-05.0s'
        chosen: runs/commission-sim-sma/sma1/pulse-05.0s
        hold: runs/commission-sim-sma/sma1/pulse-04.5s
      strokes_mm:
        '2': 0.0158
        '4': 0.7441
        '4.5': 0.876
        '5': 0.876
      catch_duty: 26.0
      scan_duty: 21.07
      hold_checks:
      - 'duty 21.07: drifted 0.0100 mm in 7 s (limit 0.01 mm over 60 s); 1.53 um/s at 1.13 um/s per count
        is 1.35 counts short: next try 2 rungs up'
      - 'duty 23.23: held 0.0032 mm in 60 s (limit 0.01 mm over 60 s)'
      load_zero_n: 3.263
      device_s: 358.3
  sma2:
    heat_s: 3.0
    phase_resistances:
      r_mf_ohm: 1.41303
      r_as_ohm: 1.44743
      r_af_ohm: 1.3921
      r_ms_ohm: 1.35991
      stroke_mm: 0.7253
    hold_duty: 12.75
    provenance:
      date: '2026-12-18T06:32:21Z'
      port: sim://?wires=sma1,sma2&ambient=24
      firmware: smarig-sim 0.1.0
      smarig_version: 0.1.0
      ambient_c: 24.0
      runs:
        pulses:
        - '1.5 s: runs/commission-sim-sma/sma2/pulse-01.5s'
        - '2.5 s: runs/commission-sim-sma/sma2/pulse-02.5s'
        - '3 s: runs/commission-sim-sma/sma2/pulse-03.0s'
        - '4 s: runs/commission-sim-sma/sma2/pulse-04.0s'
        chosen: runs/commission-sim-sma/sma2/pulse-03.0s
        hold: runs/commission-sim-sma/sma2/pulse-04.0s
      strokes_mm:
        '1.5': 0.0109
        '2.5': 0.5192
        '3': 0.7294
        '4': 0.7294
      catch_duty: 34.54
      scan_duty: 10.49
      hold_checks:
      - 'duty 10.49: drifted 0.0100 mm in 7 s (limit 0.01 mm over 60 s); 1.52 um/s at 1.59 um/s per count
        is 0.95 counts short: next try 2 rungs up'
      - 'duty 11.56: drifted 0.0078 mm in 10 s; creeping 0.68 um/s over the last 10 s: 0.042 mm by 60
        s (limit 0.01 mm over 60 s)'
      - 'duty 12.14: drifted 0.0039 mm in 11 s; creeping 0.33 um/s over the last 10 s: 0.020 mm by 60
        s (limit 0.01 mm over 60 s)'
      - 'duty 12.75: held 0.0024 mm in 60 s (limit 0.01 mm over 60 s)'
      load_zero_n: 3.263
      device_s: 433.2
