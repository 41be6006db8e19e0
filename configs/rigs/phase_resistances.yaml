# Phase resistances of the simulated SMA1 and SMA2 (sim://, ambient 24 °C), by
# 'smarig identify --write' on one 5 V binary cycle of each wire (the shortest pulse
# in 0.5 s steps from 3 s that identify accepts as a major loop: sma1 5 s, sma2 3.5 s):
#   W='rig.wires=[{name: sma1, preset: sma1}, {name: sma2, preset: sma2}]'
#   smarig run binary --port 'sim://?ambient=24' --recipe configs/binary.yaml --set "$W" \
#     --set 'controller.wires=[sma1]' --set controller.heat_s=5 --set duration_s=120 --out /tmp/id_sma1
#   smarig identify /tmp/id_sma1 --wire sma1 --write /tmp/ph_sma1.yaml   (and the same for sma2)
# then the two fragments merged (sma1 2026-12-13; sma2 re-identified 2026-12-17 after its
# recalibration, docs/simulator.md: its 3 s loop is now complete, identify still asks 3.5 s).
# A real rig needs its own file: identify your wires and include that instead.
controller:
  phase_resistances:
    sma1:
      r_mf_ohm: 1.51417
      r_as_ohm: 1.53340
      r_af_ohm: 1.47526
      r_ms_ohm: 1.46886
      stroke_mm: 0.8749
    sma2:
      r_mf_ohm: 1.41310
      r_as_ohm: 1.44653
      r_af_ohm: 1.39161
      r_ms_ohm: 1.35896
      stroke_mm: 0.7263
