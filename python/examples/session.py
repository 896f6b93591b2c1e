"""A session: identify a flight's pitch axis from arrays, tune it, and compare with
python-control. Run from a directory holding flight.csv (written by
`cargo run --release --example write_flight_logs -- flight.ulg`)."""

import numpy as np
import control

import attune

t, u, y, r = np.loadtxt("flight.csv", delimiter=",", skiprows=1).T
keep = (t >= 4) & (t <= 96)
ident = attune.identify(t[keep], u[keep], y[keep], r=r[keep])
g = ident.model
print("identified", ident.order, "by", ident.method, "on %.1f-%.1f rad/s:" % ident.band_rad_s, ident.verdict)
print("  num", np.round(g.tfdata()[0], 3), "den", np.round(g.tfdata()[1], 3), "delay %.2f ms" % (g.delay * 1e3))

# The norm of the identified plant: attune's certified value and python-control's (SLICOT AB13DD).
value, peak = attune.hinf_norm(g)
ref, fpeak = control.linfnorm(attune.to_control(g, pade=1))
print("H-inf norm: attune %.9f at %.4f rad/s, python-control %.9f at %.4f rad/s" % (value, peak, ref, fpeak))

d = attune.tune(g, req="lbw", arch="cascade")
print(d.report(), end="")

# The same loop rebuilt in python-control from the gains and the model (the delay as a 5th-order
# Padé approximant): the cascade's rate loop u = -(PI(s) + K_D s) ω, its angle loop
# ω_d = -K_R θ through PI(s), broken at the angle output. Its margins are the report's.
k = d.gains
s = control.tf("s")
plant = attune.to_control(g, pade=5)
pi = k["kp"] + k["ki"] / s
angle_loop = control.minreal(k["kr"] * pi * plant / (s * (1 + (pi + k["kd"] * s) * plant)), verbose=False)
gm, pm, wcg, wcp = control.margin(angle_loop)
print("python-control: gain margin %.2f dB at %.2f rad/s, phase margin %.2f deg at %.3f rad/s"
      % (20 * np.log10(gm), wcg, pm, wcp))
