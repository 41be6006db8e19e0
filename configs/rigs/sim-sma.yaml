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
      r_mf_ohm: 1.51417
      r_as_ohm: 1.5334
      r_af_ohm: 1.47526
      r_ms_ohm: 1.46886
      stroke_mm: 0.8749
    hold_duty: 21.72
    provenance:
      date: '2026-12-17T20:10:34Z'
      port: sim://?wires=sma1,sma2&ambient=24
      firmware: smarig-sim 0.1.0
      smarig_version: 0.1.0
      ambient_c: 24.0
      runs:
        pulses:
        - '1 s: runs/commission-sim-sma/sma1/pulse-01.0s'
        - '2 s: runs/commission-sim-sma/sma1/pulse-02.0s'
        - '4 s: runs/commission-sim-sma/sma1/pulse-04.0s'
        - '4.5 s: runs/commission-sim-sma/sma1/pulse-04.5s'
        - '5 s: runs/commission-sim-sma/sma1/pulse-05.0s'
        - '6 s: runs/commission-sim-sma/sma1/pulse-06.0s'
        chosen: runs/commission-sim-sma/sma1/pulse-05.0s
        hold: runs/commission-sim-sma/sma1/hold
      strokes_mm:
        '1': 0.0011
        '2': 0.0158
        '4': 0.7441
        '4.5': 0.876
        '5': 0.876
        '6': 0.876
      catch_duty: 25.57
      load_zero_n: 3.263
      device_s: 409.1
  sma2:
    heat_s: 3.5
    phase_resistances:
      r_mf_ohm: 1.4131
      r_as_ohm: 1.44653
      r_af_ohm: 1.39161
      r_ms_ohm: 1.35896
      stroke_mm: 0.7263
    hold_duty: 10.65
    provenance:
      date: '2026-12-17T20:10:45Z'
      port: sim://?wires=sma1,sma2&ambient=24
      firmware: smarig-sim 0.1.0
      smarig_version: 0.1.0
      ambient_c: 24.0
      runs:
        pulses:
        - '1 s: runs/commission-sim-sma/sma2/pulse-01.0s'
        - '2 s: runs/commission-sim-sma/sma2/pulse-02.0s'
        - '3 s: runs/commission-sim-sma/sma2/pulse-03.0s'
        - '3.5 s: runs/commission-sim-sma/sma2/pulse-03.5s'
        - '4 s: runs/commission-sim-sma/sma2/pulse-04.0s'
        chosen: runs/commission-sim-sma/sma2/pulse-03.5s
        hold: runs/commission-sim-sma/sma2/hold
      strokes_mm:
        '1': 0.0011
        '2': 0.2553
        '3': 0.7294
        '3.5': 0.7294
        '4': 0.7294
      catch_duty: 37.89
      load_zero_n: 3.263
      device_s: 449.9
