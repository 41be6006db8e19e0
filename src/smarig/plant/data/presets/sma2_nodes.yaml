# sma2_nodes: written by `smarig calibrate-presets` from data/thesis_figures.yaml
# (docs/simulator.md, Calibration). Do not edit by hand: re-run the command.
name: sma2_nodes
ambient_c: 24.0
diameter_m: 0.0005
length_m: 0.14
density_kg_m3: 6500.0
specific_heat_j_kgk: 836.8
latent_heat_j_kg: 24200.0
h0_w_m2k: 62.44726215667988
h_slope_w_m2k2: 1.1337017176114681e-09
as_c: 60.94715374808575
af_c: 65.9471537657853
ms_c: 42.64502117524174
mf_c: 35.04794146563958
q_c: -0.007724832074721633
e_c: 42.65274600731646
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
stroke_m: 0.0007552008635869655
alpha_m_per_k: 7.651496032967752e-06
alpha_a_per_k: 1.4893342795232241e-05
youngs_m_pa: 28000000000.0
youngs_a_pa: 70000000000.0
r_ref_c: 24.0
r_m_ohm: 1.4045000845005955
r_m_slope_ohm_k: 0.0011661343423837963
r_a_ohm: 1.3166230158146335
r_a_slope_ohm_k: 0.001695937993015615
r_lead_ohm: 0.4349161685330294
xi0: 0.0
n_nodes: 24
conductivity_w_mk: 15.0
end_heat_capacity_j_k: 2.986712500906777
end_contact_w_k: 0.2
end_frame_w_k: 0.002001981604261914
lead_heat_fraction: 0.1
lead_tcr_per_k: 0.0039
