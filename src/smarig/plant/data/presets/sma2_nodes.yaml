# sma2_nodes: written by `smarig calibrate-presets` from data/thesis_figures.yaml
# (docs/simulator.md, Calibration). Do not edit by hand: re-run the command.
name: sma2_nodes
ambient_c: 24.0
diameter_m: 0.0005
length_m: 0.14
density_kg_m3: 6500.0
specific_heat_j_kgk: 836.8
latent_heat_j_kg: 24200.0
h0_w_m2k: 62.82035332956242
h_slope_w_m2k2: 0.00021344322012132864
as_c: 67.12840862955821
af_c: 72.12840865457049
ms_c: 45.761048688743465
mf_c: 38.9150331990882
q_c: -1.0244732486341945e-05
e_c: 45.76105893347595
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
stroke_m: 0.0007513551940415501
alpha_m_per_k: 1.0789660891510065e-05
alpha_a_per_k: 1.4999960959224283e-05
youngs_m_pa: 28000000000.0
youngs_a_pa: 70000000000.0
r_ref_c: 24.0
r_m_ohm: 1.4040687699569687
r_m_slope_ohm_k: 0.001056102822904664
r_a_ohm: 1.3222609766789637
r_a_slope_ohm_k: 0.0012651402269213544
r_lead_ohm: 0.24991311988876386
xi0: 0.0
n_nodes: 24
conductivity_w_mk: 15.0
end_heat_capacity_j_k: 0.2869849610142782
end_contact_w_k: 0.2
end_frame_w_k: 0.02
lead_heat_fraction: 0.1
lead_tcr_per_k: 0.0039
ttr_spread_k: 4.187069205373218
