# A wire unlike the simulated SMA1 and SMA2, for the commissioning tests: SMA2's
# plant with its heating transformation temperatures (As, Af) 10 % lower, its
# cooling ones (Ms, Mf and the minor-loop MS_s, MS_f) 10 % higher, in degC (a
# narrower hysteresis), and 15 % more convection (h0), so neither wire's heating
# time nor hold duty fits it. (A wire with every temperature 12 % higher needs a
# pulse past the heat budget of a 0.5 mm x 140 mm wire at 5 V, and commissioning
# rightly stops on it.)
base: sma2
as_c: 63.8      # sma2 70.9
af_c: 72.0      # sma2 80.0
ms_c: 58.9      # sma2 53.5
mf_c: 42.5      # sma2 38.6
ms_s_c: 56.2    # sma2 51.1
ms_f_c: 31.8    # sma2 28.9
e_c: 84.8       # sma2 79.4 (q + e = Ms)
h0_w_m2k: 53.1  # sma2 46.2
