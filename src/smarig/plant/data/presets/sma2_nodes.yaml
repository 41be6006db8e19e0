# sma2_nodes: written by `smarig calibrate-presets` from data/thesis_figures.yaml
# (docs/simulator.md, Calibration). Do not edit by hand: re-run the command.
name: sma2_nodes
ambient_c: 24.0
diameter_m: 0.0005
length_m: 0.14
density_kg_m3: 6500.0
specific_heat_j_kgk: 836.8
latent_heat_j_kg: 24200.0
h0_w_m2k: 56.235631534546
h_slope_w_m2k2: 0.030045917422949795
as_c: 63.06377793224661
af_c: 68.06377793258613
ms_c: 46.741661831256074
mf_c: 37.049692761219596
q_c: -1.4627796440262628
e_c: 48.20444147528234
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
stroke_m: 0.0007404548444559517
alpha_m_per_k: 1.1041889616479276e-05
alpha_a_per_k: 1.1413635477040073e-05
youngs_m_pa: 28000000000.0
youngs_a_pa: 70000000000.0
r_ref_c: 24.0
r_m_ohm: 1.4031257603009217
r_m_slope_ohm_k: 0.001168425552875631
r_a_ohm: 1.31400511540548
r_a_slope_ohm_k: 0.0015608202304422591
r_lead_ohm: 0.3345707234878599
xi0: 0.0
n_nodes: 24
conductivity_w_mk: 15.0
end_heat_capacity_j_k: 0.4819640296264585
end_contact_w_k: 0.2
end_frame_w_k: 0.02
lead_heat_fraction: 0.1
lead_tcr_per_k: 0.0039
ttr_spread_k: 1.2265533842865908
