# Chapter 6 identification experiment: a slow triangular heating voltage whose
# peaks decay from 2.35 V to 1.47 V, each triangle returning to 0 V, on the
# chapter 6 wire (preset ch6, 22 °C, pretension 2.75 N). The displacement-
# voltage plot shows the major loop and the nested minor loops.
# The digest's slope (5.88e-3 V/s) and total (~1000 s) do not fit six full
# triangles to 0 V; we keep the peaks and the ~1000 s duration (slope
# 2.35e-2 V/s, still quasi-static next to the wire's ~4 s thermal time
# constant). See docs/recipes.md.
mode: profile
description: Chapter 6 decaying triangles, 2.35 V to 1.47 V peaks
duration_s: 1010

rig:
  wires:
    - name: ch6
      preset: ch6
  ambient_c: 22

controller:
  start_s: 5
  segments:
    - kind: triangles
      peaks: [2.35, 2.174, 1.998, 1.822, 1.646, 1.47]
      trough: 0.0
      slope_per_s: 0.0235

interlocks:
  max_full_power_s: 15
