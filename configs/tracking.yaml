# Model-based displacement tracking (docs/tracking.md): inverse-model feedforward
# from a wire model, a state observer on the measured displacement and resistance,
# and a PI on what is left. SMA1 alone tracks a 0.01 Hz sine over 0.1-0.7 mm;
# SMA2 stays off.
#   smarig run tracking --port sim:// --recipe configs/tracking.yaml
#   ... --set controller.model=file:mywire.yaml     (a smarig fit file: docs/tracking.md)
mode: tracking
description: model-based tracking, sine 0.01 Hz over 0.1-0.7 mm on SMA1
duration_s: 310

rig:
  wires:
    - {name: sma1, preset: sma1, r_shunt_ohm: 1.1}
    - {name: sma2, preset: sma2, r_shunt_ohm: 1.1}
  sample_rate_hz: 20
  ambient_c: 24

filter: {order: 3, cutoff_hz: 2.0}
interlocks: {max_full_power_s: 15}

controller:
  wire: sma1
  model: sma1          # a preset name or file:PATH (smarig fit output)
  reference: {kind: sine, offset_mm: 0.4, amplitude_mm: 0.3, period_s: 100, cycles: 2,
              phase_deg: -90, lead_s: 20, start_s: 5}
  horizon_s: 1.0
  gains: {kp: 200, ki: 40}
  observer: {disp_gain: 0.3, resistance_gain: 0.01, max_step_k: 2.0}
  cool_s: 80
