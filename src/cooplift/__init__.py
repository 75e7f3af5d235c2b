"""cooplift: simulation and control of quadcopter teams that carry a payload together.

    import cooplift as cl
    sc = cl.load_scenario("thesis/3.2.2")
    traj = cl.simulate(sc)
    traj.summary()
"""

__version__ = "0.1.0"

from . import _jitcache  # noqa: E402

_jitcache.configure()


from .loading import builtin_names, from_dict, load_scenario, variant  # noqa: E402
from .schema import Scenario, ScenarioError  # noqa: E402
from .simulate import SimulationFailed, simulate  # noqa: E402
from .trajectory import Trajectory  # noqa: E402
from .linear import linearize  # noqa: E402
from .stability import stability_region  # noqa: E402

__all__ = ["Scenario", "ScenarioError", "SimulationFailed", "Trajectory", "builtin_names",
           "from_dict", "linearize", "load_scenario", "simulate", "stability_region", "variant",
           "__version__"]
