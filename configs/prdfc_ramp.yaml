# PRDFC (thesis chapter 5): ramp to 1.4 mm in 30 s, held 30 s (thesis chapter 5).
# SMA1 tracks the reference up to its part (identified stroke - margin_mm), then
# is held at R_ms while SMA2 tracks the rest; when the reference falls, the held
# wire is released and extends without latency.
#   smarig run prdfc --port sim:// --recipe configs/prdfc_ramp.yaml
# Compare: smarig run displacement --port sim:// --recipe configs/displacement_ramp.yaml
mode: prdfc
description: PRDFC, ramp to 1.4 mm in 30 s, held 30 s (thesis chapter 5)
duration_s: 200
include: rigs/sim-sma.yaml   # phase resistances and first hold duties (smarig commission)

rig:
  wires:
    - {name: sma1, preset: sma1, r_shunt_ohm: 1.1}
    - {name: sma2, preset: sma2, r_shunt_ohm: 1.1}
  sample_rate_hz: 20
  ambient_c: 24

filter: {order: 3, cutoff_hz: 2.0}
interlocks: {max_full_power_s: 15}

controller:
  reference: {kind: ramp, level_mm: 1.4, start_s: 5, rise_s: 30, duration_s: 30}   # up to 1.4 mm in 30 s, held 30 s
  gains: {kp: 1000, ki: 300, kd: 0}   # counts/mm, counts/(mm s); the same in displacement_ramp.yaml
  order: [sma1, sma2]
  margin_mm: 0.05
  handover_s: 2
  hold:
    kp: 4000
    ki: 200
    max_duty: 60
    # no per-wire cap: SMA2's former 11 counts is below its balance (12.4 counts since
    # its recalibration, docs/prfc.md). SMA2, the last wire, is never held here (runs
    # identical with and without the cap); held first (order [sma2, sma1], in-process
    # step, seeds 1-3) the cap let it creep 0.08-0.13 mm down its front, max_duty 60
    # 0.023-0.031 mm (docs/prdfc.md).
    learn_s: 10
    ceiling_factor: 1.1
    ramp_ohm_s: 0.001
  # Each wire's first hold starts from about the duty that holds it at its front
  # (hold_start_duty, counts): the rig fragment's commissioned hold_duty (the catch's
  # mean on sim:// 20-35 counts for SMA1, docs/prdfc.md); from 0 the catch lets it
  # extend about 0.05 mm. Set it here to override.
  cool_s: 100
