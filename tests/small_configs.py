"""Small config files for the command-line tests: a CTR-like tube that solves and fits in seconds."""

#: A planar polar load grid (3 × 5 × 3 loads) on a coarse mesh, fitted at 3 and 4 DoF.
SMALL = """\
[beam]
name = "small tube"
length = 27.0
EI = "71000*pi*(0.406**4 - 0.203**4)/64"
curvature = "1/27"
[loads]
kind = "polar"
f = [0.0, 0.0075, 3]
psi = [0.0, 6.283185307179586, 5]
m = [0.0, 0.2, 3]
[prb]
dof = [3, 4]
[mesh]
intervals = 8
degree = 4
"""
