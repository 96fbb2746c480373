"""Flag blocks that several commands share, and the reading behind them: bench logs
(``LOG...`` and the reading options ``identify``, ``compare`` and ``calibrate`` share:
``--columns``, ``--resample-hz``, ``--tare``, ``--sensor-range``, ``--p-atm-psia``), the
identified model files (``--force-model``, ``--flow-in``, ``--flow-out``,
``--volume-model``) and the controller built from them, the evaluation profile's ``--rate-mm-s``, the twin's
parameters (``--params``, ``--pwm-hz``; read by :func:`.common.load_params`), ``--seed``,
``--json`` and comma-separated names.

The parser class, the argument types and the output helpers are in :mod:`.common`; checks
that need several flags in :mod:`.checks`.

Long module: every flag block several commands share, with the reading behind the log
flags, is written once here so that the commands cannot drift apart.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from ..units import STANDARD_ATMOSPHERE_PSIA
from .common import number

if TYPE_CHECKING:
    import pandas as pd

    from ..control.design import DesignInputs
    from ..io.columns import Experiment
    from ..models.controller import ControllerModels
    from ..sim.params import TwinParams

#: Highest sample or resampling rate a flag accepts [Hz] (the twin's sensors: 20 kHz).
MAX_RATE_HZ = 20000.0

#: The identified model files a controller is built from: attribute -> (flag, metavar).
MODEL_FLAGS: dict[str, tuple[str, str]] = {
    "force_model": ("--force-model", "FORCE.json"),
    "flow_in": ("--flow-in", "FLOW.json"),
    "flow_out": ("--flow-out", "FLOW.json"),
    "volume_model": ("--volume-model", "VOLUME.json"),
}
#: ``--help`` of the model flags when each is optional (the paper's model is the default).
_OPTIONAL_MODEL_HELP = {
    "force_model": "identified force model (default eq. 4)",
    "flow_in": "identified inlet map (default eq. 7)",
    "flow_out": "identified outlet map (default eq. 6)",
    "volume_model": "identified volume bounds (default: the paper's)",
}
#: ``--help`` of the model flags when the force model and both maps are required.
_REQUIRED_MODEL_HELP = {
    "force_model": "identified force model (identify force --save)",
    "flow_in": "identified inlet map",
    "flow_out": "identified outlet map",
    "volume_model": "identified volume fit (bounds of V(z) and the area; recommended)",
}


def add_log_args(p: argparse.ArgumentParser, *, many: bool = True) -> None:
    """Add the log-reading arguments (LOG..., --columns, --resample-hz, --sensor-range,
    --p-atm-psia, --json).

    The logs are read by :func:`read_logs`.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    many : bool
        Accept several logs (pooled) rather than one.
    """
    what = ("CSV, Parquet or MAT logs, pooled" if many else "one CSV, Parquet or MAT log")
    p.add_argument("logs", nargs="+" if many else 1, metavar="LOG",
                   help=f"{what}; columns with unit suffixes (time_s, z_mm, pressure_psi gauge, "
                        "force_N, flow_lpm, duty_in_pct, ...)")
    add_reading_args(p)
    add_json_arg(p, "print the result as JSON on stdout")


def add_reading_args(p: argparse.ArgumentParser) -> None:
    """Add the options every log-reading command shares (``identify``, ``compare``,
    ``calibrate``): ``--columns``, ``--resample-hz``, ``--tare``, ``--sensor-range``,
    ``--p-atm-psia``.

    Read by :func:`read_paths` (``--tare`` by :func:`subtract_tare`).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--columns", metavar="OLD=NEW,...", help="rename columns before reading units")
    p.add_argument("--resample-hz", type=number(unit="Hz", lo=0.0, lo_open=True, hi=MAX_RATE_HZ),
                   metavar="HZ",
                   help="align channels recorded at different rates onto one clock [Hz]")
    p.add_argument("--tare", "--subtract-tare", dest="tare", action="store_true",
                   help="subtract the load cell's offset, its median reading at rest (z <= 0), from "
                        "force_N (each force log's own)")
    add_sensor_range_arg(p)
    add_atmosphere_arg(p)


def add_sensor_range_arg(p: argparse.ArgumentParser) -> None:
    """Add ``--sensor-range NAME=LO:HI`` (repeatable): a sensor's range in NAME's unit.

    Read by :func:`pneuhaptic.io.readings.parse_sensor_ranges`; it replaces the default
    range of that column (:data:`pneuhaptic.io.readings.SENSOR_RANGE`).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--sensor-range", action="append", metavar="NAME=LO:HI",
                   help="a sensor's range in NAME's unit, e.g. pressure_bar=0:10 (repeat per sensor; "
                        "default: pressure -15..60 psi gauge, supply -15..150 psi gauge, force "
                        "-200..5000 N, z -10..100 mm, flow -1..200 L/min, duty -0.5..100.5 percent)")


def read_logs(args: argparse.Namespace, required: list[str], *, experiment: Experiment | None = None,
              supply_psi: float | None = None) -> pd.DataFrame:
    """Read the command's logs with its column map, resampling and atmosphere.

    With ``--resample-hz`` the logs are read once as recorded, the resampled size is
    checked against the memory budget (``--max-memory-gb``), then they are resampled.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command with :func:`add_log_args`.
    required : list of str
        Columns that must be present (log convention, e.g. ``"z_mm"``).
    experiment : {"force", "flow", "sweep", "volume"}, optional
        The experiment the logs record, for the range checks that catch unit mistakes.
    supply_psi : float, optional
        Supply gauge pressure [psi] when the logs have no ``supply_psi`` column.

    Returns
    -------
    pandas.DataFrame
    """
    return read_paths(args, args.logs, required, experiment=experiment, supply_psi=supply_psi)


def read_paths(args: argparse.Namespace, paths: list[Any], required: list[str], *,
               experiment: Experiment | None = None, supply_psi: float | None = None) -> pd.DataFrame:
    """Read log files with the reading options of :func:`add_reading_args` (pooled).

    ``--tare`` is not applied here: the force estimator subtracts its own estimate
    (``identify force``), and ``compare`` and ``calibrate`` call :func:`subtract_tare`.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command with :func:`add_reading_args`.
    paths : list of str or Path
        The files.
    required : list of str
        Columns that must be present.
    experiment : {"force", "flow", "sweep", "volume"}, optional
        The experiment the logs record (range checks).
    supply_psi : float, optional
        Supply gauge pressure [psi] when the logs have no ``supply_psi`` column.

    Returns
    -------
    pandas.DataFrame
    """
    from ..io.logs import parse_column_map, read_log
    from ..io.readings import parse_sensor_ranges
    from .checks import check_memory

    columns = parse_column_map(args.columns)
    ranges = parse_sensor_ranges(getattr(args, "sensor_range", None))
    if args.resample_hz is not None:
        raw = read_log(paths, required=[*required, "time_s"], columns=columns,
                       atmosphere_psia=args.p_atm_psia, experiment=experiment,
                       supply_psi=supply_psi, sensor_ranges=ranges)
        span = raw.groupby("source")["time_s"].agg(lambda t: float(t.max() - t.min()))
        rows = float((span * args.resample_hz + 1).sum())
        check_memory(args, "--resample-hz", rows * (raw.shape[1] + 1) * 8.0 * 3,
                     f"--resample-hz {args.resample_hz:g} makes {rows:.3g} samples")
    return read_log(paths, required=required, columns=columns,
                    resample_hz=args.resample_hz, atmosphere_psia=args.p_atm_psia,
                    experiment=experiment, supply_psi=supply_psi, sensor_ranges=ranges)


def subtract_tare(args: argparse.Namespace, frame: pd.DataFrame, where: str) -> pd.DataFrame:
    """With ``--tare``, ``force_N`` less the load cell's offset at rest (z <= 0), per file.

    The offset is :func:`pneuhaptic.ident.tare.estimate_tare`'s, as ``identify force
    --tare`` subtracts it.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command with :func:`add_reading_args`.
    frame : pandas.DataFrame
        Log(s) read by :func:`read_paths` (a ``source`` column per file).
    where : str
        The file(s), for the message.

    Returns
    -------
    pandas.DataFrame
        ``frame`` unchanged without ``--tare``.

    Raises
    ------
    PneuhapticError
        ``--tare`` on a log without ``force_N`` and ``z_mm``, or with too few rest samples.
    """
    if not getattr(args, "tare", False):
        return frame
    from ..errors import PneuhapticError
    from ..ident.tare import MIN_REST_SAMPLES, estimate_tare

    if not {"force_N", "z_mm"} <= set(frame.columns):
        raise PneuhapticError(f"--tare: {where} has no force_N and z_mm columns to tare")
    frame = frame.copy()
    for _, rows in frame.groupby("source").groups.items():
        part = frame.loc[rows]
        z = part["z_mm"].to_numpy(float)
        tare = estimate_tare(part["force_N"].to_numpy(float), z <= 0, channel="force_N")
        if tare.n_samples < MIN_REST_SAMPLES or tare.offset != tare.offset:
            raise PneuhapticError(f"--tare: {where} has {tare.n_samples} samples at rest (z <= 0); "
                                  f"{MIN_REST_SAMPLES} are needed to estimate the load cell's offset")
        frame.loc[rows, "force_N"] = part["force_N"] - tare.offset
    return frame


def source(args: argparse.Namespace) -> str:
    """The logs' names, recorded as a fitted model's source.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command with :func:`add_log_args`.

    Returns
    -------
    str
    """
    return ", ".join(map(str, args.logs))


def add_atmosphere_arg(p: argparse.ArgumentParser) -> None:
    """Add ``--p-atm-psia``, the local atmospheric pressure the logs' gauge pressures refer to.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--p-atm-psia", type=number(unit="psia", lo=1.0, hi=20.0),
                   default=STANDARD_ATMOSPHERE_PSIA, metavar="PSIA", help="local atmospheric pressure [psia]")


def add_model_args(p: argparse.ArgumentParser, *, required: bool = False) -> None:
    """Add ``--force-model``, ``--flow-in``, ``--flow-out`` and ``--volume-model``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    required : bool
        The force model and both flow maps must be given (a design from identified models
        only, as ``tune``'s); the volume fit stays optional. The help then says where each
        file comes from instead of naming the paper's default.
    """
    helps = _REQUIRED_MODEL_HELP if required else _OPTIONAL_MODEL_HELP
    for attr, (flag, metavar) in MODEL_FLAGS.items():
        p.add_argument(flag, required=required and attr != "volume_model", metavar=metavar,
                       help=helps[attr])


def load_model_files(args: argparse.Namespace) -> dict[str, Any]:
    """Load every model file of :func:`add_model_args`; a problem names the flag and the file.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command with :func:`add_model_args`.

    Returns
    -------
    dict
        Attribute (``force_model``, ``flow_in``, ``flow_out``, ``volume_model``) -> the
        loaded model, or None where the flag is not given.

    Raises
    ------
    ParameterError
        A file that cannot be read or is not that kind of model (one line with the flag).
    """
    from ..models.flow import FlowMap
    from ..models.force import ForceModel
    from ..models.volume import VolumeFit
    from .checks import load_model

    loaders: dict[str, Any] = {
        "force_model": ForceModel.load,
        "flow_in": lambda path: FlowMap.load(path, valve="in"),
        "flow_out": lambda path: FlowMap.load(path, valve="out"),
        "volume_model": VolumeFit.load,
    }
    return {attr: load_model(flag, getattr(args, attr), loaders[attr])
            for attr, (flag, _) in MODEL_FLAGS.items()}


def controller_models(args: argparse.Namespace, *, supply_psi: float) -> ControllerModels:
    """The controller's models from the files of :func:`add_model_args` (defaults: the paper's).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command with :func:`add_model_args` (checked by
        :func:`load_model_files`).
    supply_psi : float
        Supply gauge pressure the controller assumes [psi].

    Returns
    -------
    pneuhaptic.models.controller.ControllerModels
    """
    from ..workflows.evaluate import controller_models as from_files

    return from_files(args.force_model, args.flow_in, args.flow_out, args.volume_model,
                      supply_psi=supply_psi)


def design_inputs(args: argparse.Namespace, models: ControllerModels, params: TwinParams,
                  **kwargs: Any) -> DesignInputs:
    """The gain design's inputs from the flow maps and volume fit given (``tune``'s procedure).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command with :func:`add_model_args`; ``--flow-in`` and
        ``--flow-out`` given.
    models : pneuhaptic.models.controller.ControllerModels
        The models built from the same files (:func:`controller_models`).
    params : pneuhaptic.sim.params.TwinParams
        The bench settings: PWM frequency [Hz] and the controller's sample rate [Hz].
    **kwargs
        ``margin`` [-] and ``valve_delay_s`` [s], as
        :func:`pneuhaptic.workflows.controllers.inputs_from_files` takes them.

    Returns
    -------
    pneuhaptic.control.design.DesignInputs
    """
    from ..workflows.controllers import inputs_from_files

    return inputs_from_files(models, args.flow_in, args.flow_out, args.volume_model,
                             pwm_hz=params.pwm_hz, sample_rate_hz=params.sensors.sample_rate_hz,
                             **kwargs)


def add_afs_rate_arg(p: argparse.ArgumentParser, help: str) -> None:
    """Add ``--rate-mm-s``: the evaluation profile's compression rate, 0-200 mm/s, default 8.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    help : str
        The flag's help (what else the rate sets in this command).
    """
    p.add_argument("--rate-mm-s", type=number(unit="mm/s", lo=0.0, hi=200.0, lo_open=True),
                   default=8.0, metavar="MM_S", help=help)


def add_params_arg(p: argparse.ArgumentParser, help: str = "twin parameters", *,
                   metavar: str = "TOML") -> None:
    """Add ``--params``, the twin's parameter file (read by :func:`.common.load_params`).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    help : str
        The flag's help (what the parameters are for in this command).
    metavar : str
        The file's name in the usage line.
    """
    p.add_argument("--params", metavar=metavar, help=help)


def add_pwm_arg(p: argparse.ArgumentParser,
                help: str = "PWM frequency [Hz] (default: the parameters', 40)") -> None:
    """Add ``--pwm-hz``: a PWM frequency of 1-500 Hz, no default (None).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    help : str
        The flag's help (by default: it overrides the ``--params`` file's frequency).
    """
    p.add_argument("--pwm-hz", type=number(unit="Hz", lo=1.0, hi=500.0), metavar="HZ", help=help)


def add_seed_arg(p: argparse.ArgumentParser, help: str = "sensor noise seed") -> None:
    """Add ``--seed``: an integer >= 0, default 0.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    help : str
        The flag's help (what the seed draws).
    """
    p.add_argument("--seed", type=number(lo=0, integer=True), default=0, help=help)


def add_json_arg(p: argparse.ArgumentParser, help: str = "print JSON on stdout") -> None:
    """Add the ``--json`` switch (the command's result as JSON on standard output).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    help : str
        The flag's help (what the JSON holds).
    """
    p.add_argument("--json", action="store_true", help=help)


def split_names(text: str) -> list[str]:
    """A comma-separated flag value (``--curve C1, C3``) as its names, stripped, empties dropped.

    Parameters
    ----------
    text : str
        The flag's value.

    Returns
    -------
    list of str
    """
    return [name.strip() for name in text.split(",") if name.strip()]
