# A wire unlike the simulated SMA1 and SMA2, for the commissioning tests: SMA2's
# plant with every transformation temperature 12 % higher (in degC) and 15 % less
# convection (h0), so neither wire's heating time nor hold duty fits it.
base: sma2
as_c: 79.4      # sma2 70.9
af_c: 89.6      # sma2 80.0
ms_c: 59.9      # sma2 53.5
mf_c: 43.2      # sma2 38.6
ms_s_c: 57.2    # sma2 51.1
ms_f_c: 32.4    # sma2 28.9
e_c: 88.9       # sma2 79.4
h0_w_m2k: 39.3  # sma2 46.2
