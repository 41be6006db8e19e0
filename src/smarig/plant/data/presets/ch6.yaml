# ch6: written by `smarig calibrate-presets` from data/thesis_figures.yaml
# (docs/simulator.md, Calibration). Do not edit by hand: re-run the command.
name: ch6
ambient_c: 22.0
diameter_m: 0.0005
length_m: 0.14
density_kg_m3: 6500.0
specific_heat_j_kgk: 836.8
latent_heat_j_kg: 0.0
h0_w_m2k: 165.0
h_slope_w_m2k2: 0.0
as_c: 50.2
af_c: 80.1
ms_c: 28.0
mf_c: 22.0
q_c: -32.69
e_c: 60.47
t_minor_s_c: 60.8
t_minor_f_c: 75.9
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
- 0.15231788079470218
- 0.509933774834437
- 0.7086092715231785
- 1.0
increase_j:
- 0.0
- 0.16
- 0.19
- 0.1
- 0.0
increase_drop_k:
- 0.0
- 1.8999999999999986
- 9.399999999999999
- 6.299999999999997
- 0.0
stroke_m: 0.0009689435931064757
alpha_m_per_k: 0.0
alpha_a_per_k: 0.0
youngs_m_pa: 50000000000.0
youngs_a_pa: 50000000000.0
r_ref_c: 24.0
r_m_ohm: 1.0
r_m_slope_ohm_k: 0.0
r_a_ohm: 1.0
r_a_slope_ohm_k: 0.0
r_lead_ohm: 0.0
xi0: 0.0
n_nodes: 1
conductivity_w_mk: 18.0
end_heat_capacity_j_k: 0.0
end_contact_w_k: 0.05
end_frame_w_k: 0.01
lead_heat_fraction: 0.3
lead_tcr_per_k: 0.0039
ttr_spread_k: 0.0
node_grading: 1.0
