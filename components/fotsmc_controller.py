"""FotsmcController FMU: fractional-order TSMC without saturation compensation (Sec. 4.2).

S = D^(alpha-1) e1_dot + chi e1 + beta sig^(p/q)(e1); the disturbance estimate is fed forward,
fixed tanh gain, no anti-windup.

Thin adapter over
``foilsim.controllers.Fotsmc``; ports and the common gains are shared by the three
controller FMUs (``controller_slave.py``). Fractional memories sample at the communication step.
"""

from controller_slave import FOTSMC_GROUPS, ControllerSlave, controller_variables

from foilsim.controllers import Fotsmc


class FotsmcController(ControllerSlave):
    DESCRIPTION = "FOTSMC (fractional TSMC, d_hat feedforward, fixed gains)."
    CORE = Fotsmc
    GROUPS = FOTSMC_GROUPS
    VARIABLES = controller_variables(GROUPS)
