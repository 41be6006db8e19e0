# Measured figures of the source thesis that the simulated rig is calibrated on or checked
# against. Transcribed here so that a clone of the repository can re-derive the presets
# (`smarig calibrate-presets`, docs/simulator.md).
#
# Each figure:
#   id:        unique name
#   source:    where the thesis gives it (table/figure of chapter 3 or 4)
#   wire:      sma1 or sma2 (the two 0.5 mm x 140 mm NiTi wires, ambient 24 °C)
#   run:       the experiment: binary 5 V pulse of heat_s seconds (volts 5 unless given)
#   quantity:  T_ab_s, T_bc_s, T_cd_s, T_df_s, cycle_s, max_disp_mm, dip_mm,
#              disp_at_mm (displacement at time at_s after heating on), pulse_delay_s,
#              end_fall_ratio (fall rate of R at heating off over its mean fall rate:
#              `smarig identify` refuses a loop above 0.5 as too short a pulse)
#   value:     the thesis's figure
#   tol:       acceptance tolerance (absolute, in the quantity's unit; `rel` = relative)
#   use:       calibration (fitted) or check (only compared after the fit)
#   bound:     min: the thesis's value is a lower bound (the wire did at least this); the
#              row counts in the fit only while the simulated value is below it
#   hold_max_mm: the largest displacement the wire holds at a constant duty (its steady
#              contraction, the other wire idle; no `run`): what a displacement loop can
#              ask of a heated wire for good
figures:
  # Chapter 3, latency table: SMA1, 5 V pulses of 4..10 s, T_cd and maximum displacement.
  - {id: sma1_4s_Tcd, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 4}, quantity: T_cd_s, value: 7.6, tol: {rel: 0.15}, use: calibration}
  - {id: sma1_5s_Tcd, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 5}, quantity: T_cd_s, value: 13.0, tol: {rel: 0.15}, use: calibration}
  - {id: sma1_6s_Tcd, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 6}, quantity: T_cd_s, value: 16.0, tol: {rel: 0.15}, use: calibration}
  - {id: sma1_7s_Tcd, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 7}, quantity: T_cd_s, value: 17.0, tol: {rel: 0.15}, use: check}
  - {id: sma1_8s_Tcd, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 8}, quantity: T_cd_s, value: 18.5, tol: {rel: 0.15}, use: calibration}
  - {id: sma1_9s_Tcd, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 9}, quantity: T_cd_s, value: 18.6, tol: {rel: 0.15}, use: check}
  - {id: sma1_10s_Tcd, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 10}, quantity: T_cd_s, value: 20.0, tol: {rel: 0.15}, use: calibration}
  - {id: sma1_4s_max, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 4}, quantity: max_disp_mm, value: 0.75, tol: 0.03, use: calibration}
  - {id: sma1_5s_max, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 5}, quantity: max_disp_mm, value: 0.84, tol: 0.03, use: calibration}
  - {id: sma1_6s_max, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 6}, quantity: max_disp_mm, value: 0.90, tol: 0.03, use: calibration}
  - {id: sma1_7s_max, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 7}, quantity: max_disp_mm, value: 0.90, tol: 0.03, use: check}
  - {id: sma1_8s_max, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 8}, quantity: max_disp_mm, value: 0.90, tol: 0.03, use: calibration}
  - {id: sma1_9s_max, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 9}, quantity: max_disp_mm, value: 0.90, tol: 0.03, use: check}
  - {id: sma1_10s_max, source: "ch. 3 latency table (SMA1, 5 V)", wire: sma1, run: {heat_s: 10}, quantity: max_disp_mm, value: 0.90, tol: 0.03, use: check}
  # Chapter 3, the 10 s pulse described in the text (heating on at 5 s).
  - {id: sma1_10s_Tab, source: "ch. 3 text, 10 s pulse (stroke starts at 7.5 s)", wire: sma1, run: {heat_s: 10}, quantity: T_ab_s, value: 2.5, tol: {rel: 0.20}, use: check}
  - {id: sma1_10s_at10, source: "ch. 3 text, 10 s pulse (0.81 mm at 10 s)", wire: sma1, run: {heat_s: 10}, quantity: disp_at_mm, at_s: 5.0, value: 0.81, tol: 0.03, use: calibration}
  # Chapter 3, cycle breakdown table at the chosen heating times.
  - {id: sma1_Tab, source: "ch. 3 cycle table (SMA1, 5 s)", wire: sma1, run: {heat_s: 5}, quantity: T_ab_s, value: 1.8, tol: {rel: 0.20}, use: calibration}
  - {id: sma1_Tbc, source: "ch. 3 cycle table (SMA1, 5 s)", wire: sma1, run: {heat_s: 5}, quantity: T_bc_s, value: 3.2, tol: {rel: 0.20}, use: calibration}
  - {id: sma1_Tdf, source: "ch. 3 cycle table (SMA1, 5 s)", wire: sma1, run: {heat_s: 5}, quantity: T_df_s, value: 36.0, tol: {rel: 0.20}, use: calibration}
  - {id: sma1_cycle, source: "ch. 3 cycle table (SMA1, 5 s)", wire: sma1, run: {heat_s: 5}, quantity: cycle_s, value: 54.0, tol: {rel: 0.05}, use: calibration}
  - {id: sma2_Tab, source: "ch. 3 cycle table (SMA2, 3 s)", wire: sma2, run: {heat_s: 3}, quantity: T_ab_s, value: 1.7, tol: {rel: 0.20}, use: calibration}
  - {id: sma2_Tbc, source: "ch. 3 cycle table (SMA2, 3 s)", wire: sma2, run: {heat_s: 3}, quantity: T_bc_s, value: 1.3, tol: {rel: 0.20}, use: calibration}
  - {id: sma2_Tcd, source: "ch. 3 cycle table (SMA2, 3 s)", wire: sma2, run: {heat_s: 3}, quantity: T_cd_s, value: 14.0, tol: {rel: 0.20}, use: calibration}
  - {id: sma2_Tdf, source: "ch. 3 cycle table (SMA2, 3 s)", wire: sma2, run: {heat_s: 3}, quantity: T_df_s, value: 37.0, tol: {rel: 0.20}, use: calibration}
  - {id: sma2_cycle, source: "ch. 3 cycle table (SMA2, 3 s)", wire: sma2, run: {heat_s: 3}, quantity: cycle_s, value: 55.0, tol: {rel: 0.05}, use: calibration}
  - {id: sma2_max, source: "ch. 3 cycle table (SMA2, 3 s); ch. 4 corner table", wire: sma2, run: {heat_s: 3}, quantity: max_disp_mm, value: 0.71, tol: 0.03, use: calibration}
  # Ch. 3/4: 3 s is SMA2's heating time without overheating and its major loop (the
  # stroke stops growing there): a 4 s pulse gives the same maximum.
  - {id: sma2_4s_max, source: "ch. 3 (3 s avoids overheating SMA2); ch. 4 (3 s is its major loop)", wire: sma2, run: {heat_s: 4}, quantity: max_disp_mm, value: 0.71, tol: 0.02, use: calibration}
  - {id: sma2_3s_major, source: "ch. 4 (SMA2's phase resistances are read from its 3 s pulse: R has stopped falling at heating off)", wire: sma2, run: {heat_s: 3}, quantity: end_fall_ratio, value: 0.0, tol: 0.25, use: calibration}
  # Chapter 3 text / chapter 4 corner table: the dip before the stroke (displacement minimum).
  - {id: sma1_dip, source: "ch. 3 text; ch. 4 corner table (SMA1 minimum)", wire: sma1, run: {heat_s: 5}, quantity: dip_mm, value: -0.08, tol: 0.03, use: calibration}
  - {id: sma2_dip, source: "ch. 4 corner table (SMA2 minimum)", wire: sma2, run: {heat_s: 3}, quantity: dip_mm, value: -0.02, tol: 0.03, use: calibration}
  # Chapter 4, Fig. 4-23: binary run at 24 °C with and without reading resistance while
  # cooling: martensite finish at 71 s with reading, 68 s without.
  - {id: sma1_pulse_delay, source: "ch. 4 Fig. 4-23 (martensite finish 71 s vs 68 s)", wire: sma1, run: {heat_s: 5}, quantity: pulse_delay_s, value: 3.0, tol: 1.0, use: check}
  # Chapters 4 and 5: what a heated wire holds. PRDFC's ramp (ch. 5): SMA1's displacement
  # PI tracked part 1 of the reference up to D1, about 0.8 mm, and SMA2 the rest; on a
  # slow ramp each wire heats from martensite step by step, so this is the displacement
  # it holds at a steady duty (hold_max_mm), not the stroke a full pulse gives. SMA2's
  # rest: 1.4 mm less SMA1 held at R_ms near 0.76 mm, 0.64 mm, the level its displacement
  # PI held for 60 s (ch. 4). The thesis says the wires did this: lower bounds.
  - {id: sma2_hold, source: "ch. 5 ramp, SMA2's part (1.4 - 0.76 mm); ch. 4 (its displacement PI held 0.64 mm for 60 s)", wire: sma2, quantity: hold_max_mm, value: 0.64, tol: 0.01, bound: min, use: calibration}
  - {id: sma1_hold, source: "ch. 5 ramp (SMA1's displacement PI tracked part 1 up to D1, 0.8 mm)", wire: sma1, quantity: hold_max_mm, value: 0.80, tol: 0.02, bound: min, use: calibration}
# Chapter 4 corner-resistance table: the resistance lines of each wire are solved through
# these (after the thermal fit), at the simulated states of the corner points.
corners:
  source: "ch. 4 phase-resistance table"
  sma1: {R_mf: 1.515, R_as: 1.535, R_af: 1.480, R_ms: 1.470}
  sma2: {R_mf: 1.413, R_as: 1.445, R_af: 1.390, R_ms: 1.360}

# Chapter 6 parameter table (its own wire: ambient 22 °C, pretension 2.75 N): the ch6 preset
# is this table as printed (the chapter's lumped model, eq. 6-1), not a fit.
ch6:
  source: "ch. 6 parameter table"
  ambient_c: 22.0
  density_kg_m3: 6500.0
  specific_heat_j_kgk: 836.8
  h_w_m2k: 165.0
  r_ohm: 1.0
  as_c: 50.2
  af_c: 80.1
  ms_c: 28.0
  mf_c: 22.0
  q_c: -32.69
  e_c: 60.47
  g_mm: 0.96
  t_minor_s_c: 60.8
  t_minor_f_c: 75.9
  ms_s_c: 51.1
  ms_f_c: 28.9
  ms_poly: [5.24, -12.80, 11.50, -4.94, 1.00]
  loops:  # T_i, T_ii, j_i of loops 2, 3, 4
    - [63.1, 61.2, 0.16]
    - [68.5, 59.1, 0.19]
    - [71.5, 65.2, 0.10]
