# sma1_nodes: written by `smarig calibrate-presets` from data/thesis_figures.yaml
# (docs/simulator.md, Calibration). Do not edit by hand: re-run the command.
name: sma1_nodes
ambient_c: 24.0
diameter_m: 0.0005
length_m: 0.14
density_kg_m3: 6500.0
specific_heat_j_kgk: 836.8
latent_heat_j_kg: 24200.0
h0_w_m2k: 61.12885592730179
h_slope_w_m2k2: 3.7625321858183167e-17
as_c: 67.9657136253264
af_c: 96.42824350101984
ms_c: 60.96167314171447
mf_c: 39.223464458239974
q_c: -29.999999983363907
e_c: 90.96167312507838
t_minor_s_c: null
t_minor_f_c: null
ms_s_c: 51.1
ms_f_c: 28.9
ms_poly:
- 5.24
- -12.8
- 11.5
- -4.94
- 1.0
increase_nt:
- 0.0
- 1.0
increase_j:
- 0.0
- 0.0
increase_drop_k:
- 0.0
- 0.0
stroke_m: 0.0009906957133134168
alpha_m_per_k: 7.520784774916567e-06
alpha_a_per_k: 1.499836827315411e-05
youngs_m_pa: 28000000000.0
youngs_a_pa: 70000000000.0
r_ref_c: 24.0
r_m_ohm: 1.5109859100139853
r_m_slope_ohm_k: 0.0005473086602544954
r_a_ohm: 1.4398340476626446
r_a_slope_ohm_k: 0.0004971697968520284
r_lead_ohm: 0.42186423641513815
xi0: 0.0
n_nodes: 24
conductivity_w_mk: 15.0
end_heat_capacity_j_k: 0.1003437281291781
end_contact_w_k: 0.2
end_frame_w_k: 0.02
lead_heat_fraction: 0.1
lead_tcr_per_k: 0.0039
