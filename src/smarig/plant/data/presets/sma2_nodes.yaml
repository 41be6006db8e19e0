# sma2_nodes: written by `smarig calibrate-presets` from data/thesis_figures.yaml
# (docs/simulator.md, Calibration). Do not edit by hand: re-run the command.
name: sma2_nodes
ambient_c: 24.0
diameter_m: 0.0005
length_m: 0.14
density_kg_m3: 6500.0
specific_heat_j_kgk: 836.8
latent_heat_j_kg: 24200.0
h0_w_m2k: 45.71622764613634
h_slope_w_m2k2: 0.12595465853504725
as_c: 64.26789538081363
af_c: 69.26789538456663
ms_c: 49.90625761410159
mf_c: 39.88802943483023
q_c: -0.4856266419658084
e_c: 50.3918842560674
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
stroke_m: 0.0007552625689251934
alpha_m_per_k: 1.1113314132510586e-05
alpha_a_per_k: 1.2894436203731354e-05
youngs_m_pa: 28000000000.0
youngs_a_pa: 70000000000.0
r_ref_c: 24.0
r_m_ohm: 1.4021523345512157
r_m_slope_ohm_k: 0.001118828500128047
r_a_ohm: 1.3057850909609068
r_a_slope_ohm_k: 0.0016779145094707659
r_lead_ohm: 0.34998820898696326
xi0: 0.0
n_nodes: 24
conductivity_w_mk: 15.0
end_heat_capacity_j_k: 0.05986926432603586
end_contact_w_k: 0.2
end_frame_w_k: 0.02
lead_heat_fraction: 0.1
lead_tcr_per_k: 0.0039
ttr_spread_k: 1.5285399763537306
