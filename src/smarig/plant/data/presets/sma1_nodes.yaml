# sma1_nodes: written by `smarig calibrate-presets` from data/thesis_figures.yaml
# (docs/simulator.md, Calibration). Do not edit by hand: re-run the command.
name: sma1_nodes
ambient_c: 24.0
diameter_m: 0.0005
length_m: 0.14
density_kg_m3: 6500.0
specific_heat_j_kgk: 836.8
latent_heat_j_kg: 24200.0
h0_w_m2k: 37.8975834984719
h_slope_w_m2k2: 0.2139088375150729
as_c: 71.74372176600512
af_c: 99.83434820681612
ms_c: 68.74648447202806
mf_c: 38.74824418201344
q_c: -29.99999999999997
e_c: 98.74648447202803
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
stroke_m: 0.0010036808059797997
alpha_m_per_k: 1.117224737746919e-05
alpha_a_per_k: 1.4730418987482265e-05
youngs_m_pa: 28000000000.0
youngs_a_pa: 70000000000.0
r_ref_c: 24.0
r_m_ohm: 1.5093356592670337
r_m_slope_ohm_k: 0.0005699461470472232
r_a_ohm: 1.4415946912673994
r_a_slope_ohm_k: 0.0004384728795480347
r_lead_ohm: 0.4430625101538772
xi0: 0.0
n_nodes: 12
conductivity_w_mk: 15.0
end_heat_capacity_j_k: 0.23023055051751629
end_contact_w_k: 0.2
end_frame_w_k: 0.02
lead_heat_fraction: 0.1
lead_tcr_per_k: 0.0039
ttr_spread_k: 1.4308737827492035
node_grading: 1.5
