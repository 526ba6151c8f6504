"""From one campaign row to its controller: the package's with the row's gains (on
another robot sized by the gain rule), or a fresh one of one's own, given the row's
nominal model; and which controllers run in the batched loop. The row's scenario and
options are :mod:`puma_ftc.campaign_build`'s."""

from __future__ import annotations

import functools

from .campaign_build import DEFAULT_ROBOT, _base, _robot, args_of, load_robot, robot_of, scenario_of
from .controllers import REGISTRY, controller_gains, make_controller

#: Controllers the batched loop runs (the others run one by one through simulate()).
BATCHED = ("aft2bc", "aft1bc", "pid")


def gains_of(params: dict) -> dict:
    """{field: value} of the gains.<controller>.<field> entries of row ``params`` (lists
    as tuples)."""
    prefix = f"gains.{params['controller']}."
    return {k[len(prefix):]: tuple(v) if isinstance(v, list) else v
            for k, v in params.items() if k.startswith(prefix)}


def build_controller(params: dict, nominal_factory=None, rate: float = 1000.0, own=None,
                     scenarios=None):
    """The controller of row ``params``.

    On the PUMA: ``make_controller``'s defaults for it (for ``aft1bc`` the twin's own, the
    paper's tuning) with the row's gains replaced. On another robot (only the controllers
    of :data:`gains.RULED`): :func:`gains.suggested_gains` for the payload-free nominal
    model over 51 configurations of the base scenario's reference at ``rate`` Hz (as
    :func:`generic_scenarios.setup` sizes them), with the row's gains replaced.
    The nominal model is ``nominal_factory()`` (None: a fresh copy of the row's robot,
    ``robot.load_puma()`` for the PUMA), made wrong by the row's ``model.scale`` and
    ``model.armature_scale`` if it has them (:func:`puma_ftc.robot.with_model_error`);
    model-based controllers get it as their model, and on another robot the gain rule
    sizes from it, as ``setup(..., model_error=)`` does for a designer who holds that
    model. ValueError for a controller without a gain rule on another robot.
    ``own``: the spec's controllers of one's own ({name: :class:`campaign_own.OwnController`});
    a row of one of them gets a fresh one (:func:`campaign_own.build_own`), given the
    nominal model if it is a NominalModelController class, on any robot. ``scenarios``: the
    spec's [scenarios] (a gain rule sizes over the reference of the row's)."""
    name = params["controller"]
    robot = robot_of(params)
    error = (params.get("model.scale", 1.0), params.get("model.armature_scale", 1.0))
    wrong = "model.scale" in params or "model.armature_scale" in params
    mine = (own or {}).get(name)
    nominal = None
    if (mine.model_based if mine is not None else REGISTRY[name][2]):  # model-based
        nominal = _nominal(nominal_factory, robot)
        if wrong:
            from .robot import with_model_error
            nominal = with_model_error(nominal, *error)
    if mine is not None:
        from .campaign_own import build_own
        return build_own(mine, nominal)
    if robot == DEFAULT_ROBOT:
        return make_controller(name, nominal, gains_of(params))
    base = rule_gains(robot, scenario_of(params, scenarios), name, rate,
                      error if wrong else None, args_of(params))
    return REGISTRY[name][0](nominal, controller_gains(name, gains_of(params), base=base))


@functools.lru_cache(maxsize=256)
def rule_gains(robot: str, scenario, controller: str, rate: float, model_error=None,
               args: str = "{}"):
    """:func:`gains.suggested_gains` of ``controller`` for preset ``robot`` over 51
    configurations of base ``scenario``'s reference (a built-in's name or an entry of
    [scenarios], called with the keyword arguments ``args``, JSON) at ``rate`` Hz, sized
    from the robot
    or, with ``model_error`` = (scale, armature_scale), from the wrong model
    :func:`robot.with_model_error` makes of it; ValueError for a controller with no rule
    (not in :data:`gains.RULED`)."""
    from .gains import reference_configurations, suggested_gains
    base = _base(robot, scenario, args)
    if not isinstance(scenario, str):  # one's own: on a copy, as its rows run
        import copy
        base = copy.deepcopy(base)
    q_path = reference_configurations(base)
    model = _robot(robot)
    if model_error is not None:
        from .robot import with_model_error
        model = with_model_error(model, *model_error)
    return suggested_gains(model, controller, q=q_path, rate=rate)


def _nominal(factory, robot):
    return factory() if factory is not None else fresh_robot(robot)


def fresh_robot(robot: str):
    """A fresh copy of preset ``robot`` for a plant or a nominal model: the PUMA as
    ``robot.load_puma()`` gives it (the campaign's plant and model before other robots
    came), another as :func:`load_robot`."""
    if robot != DEFAULT_ROBOT:
        return load_robot(robot)
    from .robot import load_puma
    return load_puma()


def is_batched(controller_name: str, robot: str = DEFAULT_ROBOT) -> bool:
    """Whether controller ``controller_name`` runs in the batched loop (:data:`BATCHED`) on
    ``robot`` (the batch's closed-form plant is the PUMA's)."""
    return controller_name in BATCHED and robot == DEFAULT_ROBOT
