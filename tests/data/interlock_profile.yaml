# Test recipe: 5 V on SMA1 for 10 s from t = 5 s, with a 3 s full-power interlock, so the
# interlock (not the recipe) ends the heating at about 8 s. smarig validate rejects the
# same in a binary recipe (controller.heat_s against interlocks.max_full_power_s); an
# open-loop profile is how the tests make the runtime interlock trip on purpose.
mode: profile
description: interlock test, 5 V for 10 s against a 3 s limit
duration_s: 60
rig:
  wires:
    - {name: sma1, preset: sma1, r_shunt_ohm: 1.1}
controller:
  start_s: 5
  segments:
    - {kind: hold, value: 5.0, duration_s: 10}
interlocks:
  max_full_power_s: 3
