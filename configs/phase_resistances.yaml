# Phase resistances of the simulated SMA1 and SMA2 (sim://, ambient 24 °C), by
# 'smarig identify --write' on one 5 V / 5 s binary cycle of each wire:
#   W='rig.wires=[{name: sma1, preset: sma1}, {name: sma2, preset: sma2}]'
#   smarig run binary --port 'sim://?ambient=24' --recipe configs/binary.yaml --set "$W" \
#     --set 'controller.wires=[sma1]' --set controller.heat_s=5 --set duration_s=120 --out /tmp/id_sma1
#   smarig identify /tmp/id_sma1 --wire sma1 --write /tmp/ph_sma1.yaml   (and the same for sma2)
# The two fragments merged (smarig version 0.1.0, 2026-12-13).
# SMA2 needs 5 s, not the thesis's 3 s: identify refuses 3 and 4 s as too short a pulse.
# A real rig needs its own file: identify your wires and include that instead.
controller:
  phase_resistances:
    sma1:
      r_mf_ohm: 1.51447
      r_as_ohm: 1.53439
      r_af_ohm: 1.46934
      r_ms_ohm: 1.47164
      stroke_mm: 0.8622
    sma2:
      r_mf_ohm: 1.41430
      r_as_ohm: 1.44379
      r_af_ohm: 1.36202
      r_ms_ohm: 1.35817
      stroke_mm: 0.7713
