"""Every outer-loop law; importing this package registers them all."""
from nmr_controllers.laws import geometric  # noqa: F401
from nmr_controllers.laws import kanayama  # noqa: F401
from nmr_controllers.laws import smc_tracker  # noqa: F401
from nmr_controllers.laws import hgo_smc  # noqa: F401
from nmr_controllers.laws import smc_stabilizer  # noqa: F401
