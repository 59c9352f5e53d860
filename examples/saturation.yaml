# The letter's scenario with a boundary layer in place of sign(s):
# sat(s / 0.05) removes the jump of e_i3 that makes the letter's trigger pile up.
controller: {switching: saturation, boundary_layer: 0.05}
trigger: {mode: witness, min_interval: 0.0}
