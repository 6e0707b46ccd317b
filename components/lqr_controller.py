"""LqrController FMU: the LQR baseline (linear state feedback with integral action on heave).

u = B2^-1 (x_d_ddot - A2 xi_d) - K [xi - xi_d; x_I (; delta - u_ff)], x_I the integral of the
heave error, K from the discrete Riccati equation of the nominal linear model sampled at the
communication step, weights by Bryson's rule (docs/decisions.md, "LQR baseline"). Told a servo
(parameters servo_time_constant [s], servo_rate_limit [rad/s]; 0 = the paper's ideal servo), the
design model includes its lag per flap, the flap rate is weighted 1/servo_rate_limit^2, and the
controller steps a replica of that servo with its commands to know delta (module docstring of
``foilsim.lqr``). Not in the paper: a linear reference row beside the three sliding-mode
controllers.

Thin adapter over ``foilsim.lqr.Lqr``; the standard controller ports (``controller_slave.py``):
it reads the states and the references with their derivatives and ignores dhat_* and the
excess inputs; s_z carries x_I [m s], s_theta and gain_hat are 0.
"""

from controller_slave import LQR_GROUPS, LQR_OUTPUTS, ControllerSlave, controller_variables

from foilsim.controllers import Lqr


class LqrController(ControllerSlave):
    DESCRIPTION = ("LQR baseline: state feedback with integral action on heave on the nominal "
                   "linear model, Bryson weights (docs/decisions.md, 'LQR baseline').")
    CORE = Lqr
    GROUPS = LQR_GROUPS
    VARIABLES = controller_variables(GROUPS, LQR_OUTPUTS, memory=False)
