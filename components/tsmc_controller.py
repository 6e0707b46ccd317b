"""TsmcController FMU: integer-order fast terminal SMC, the paper's baseline (Sec. 4.2).

S = e1_dot + chi e1 + beta sig^(p/q)(e1), power reaching law plus a fixed sign term above
the disturbance bound; no disturbance compensation, no anti-windup.

Thin adapter over
``foilsim.controllers.Tsmc``; ports and the common gains are shared by the three
controller FMUs (``controller_slave.py``). Fractional memories sample at the communication step.
"""

from controller_slave import TSMC_GROUPS, ControllerSlave, controller_variables

from foilsim.controllers import Tsmc


class TsmcController(ControllerSlave):
    DESCRIPTION = "TSMC (integer-order fast terminal SMC, sign reaching law)."
    CORE = Tsmc
    GROUPS = TSMC_GROUPS
    VARIABLES = controller_variables(GROUPS)
