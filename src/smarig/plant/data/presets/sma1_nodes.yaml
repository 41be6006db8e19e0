# sma1_nodes: written by `smarig calibrate-presets` from data/thesis_figures.yaml
# (docs/simulator.md, Calibration). Do not edit by hand: re-run the command.
name: sma1_nodes
ambient_c: 24.0
diameter_m: 0.0005
length_m: 0.14
density_kg_m3: 6500.0
specific_heat_j_kgk: 836.8
latent_heat_j_kg: 24200.0
h0_w_m2k: 45.82711792048906
h_slope_w_m2k2: 0.12601083579317093
as_c: 72.33761327877083
af_c: 95.79769984780904
ms_c: 66.13601701583755
mf_c: 36.13601701911726
q_c: -29.999999999998707
e_c: 96.13601701583626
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
stroke_m: 0.000978457142662953
alpha_m_per_k: 1.11165865501684e-05
alpha_a_per_k: 1.2954975590227827e-05
youngs_m_pa: 28000000000.0
youngs_a_pa: 70000000000.0
r_ref_c: 24.0
r_m_ohm: 1.509937860751841
r_m_slope_ohm_k: 0.0005809255060457637
r_a_ohm: 1.435408055024506
r_a_slope_ohm_k: 0.0005458608002016346
r_lead_ohm: 0.4491670526751179
xi0: 0.0
n_nodes: 24
conductivity_w_mk: 15.0
end_heat_capacity_j_k: 0.1825702312373665
end_contact_w_k: 0.2
end_frame_w_k: 0.02
lead_heat_fraction: 0.1
lead_tcr_per_k: 0.0039
ttr_spread_k: 1.4716457319199885
