"""The plant a gain search runs on: the nominal plant and N random draws around it (pure).

Sources (the shared formats of issue 14):

* the plant: a ROS 2 parameters file (``identify -o plant.yaml``: ``preset``
  plus PlantParams fields), loaded as ``params_from_preset(values.pop('preset',
  'ideal'), **values)``, or a preset name;
* its uncertainty: ``<stem>.uncertainty.json`` next to the plant file (or a
  given file), ``{"parameters": {NAME: {"value": v, "std": s}}, ...}``, s one
  standard deviation of the estimate of PlantParams field NAME.

Draws: draw 0 is the nominal plant; draws 1..N-1 replace every field with a
``std > 0`` by a normal sample around the nominal plant's value (the plant
file's, which the user may have edited since the fit) with that std, clipped
to the field's declared [low, high]; reproducible from the seed. Without an
uncertainty file, ``default_spread`` gives the inner-loop fields a relative std.
"""
from __future__ import annotations

import dataclasses
import json
import zlib
from pathlib import Path
from typing import Dict, Optional

import numpy as np

from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.params_file import read_parameters
from nmr_sim.batch.plant import NUMERIC
from nmr_sim.plant import PlantParams, params_from_preset

#: the fields ``default_spread`` perturbs: what ``identify`` fits of the inner loop, by loop kind
INNER_LOOP_FIELDS = ('deadband_linear', 'deadband_angular', 'accel_limit_v', 'accel_limit_omega',
                     'coulomb_friction', 'viscous_friction', 'command_delay', 'odom_delay')
LOOP_FIELDS = {'first_order': ('velocity_time_constant',), 'pi': ('pi_kp', 'pi_ki')}
FIELDS = {f.name: f for f in dataclasses.fields(PlantParams)}


def load_plant(path: Optional[str] = None, preset: Optional[str] = None) -> PlantParams:
    """The plant of a parameters file or of a preset (exactly one of them); NmrError if bad."""
    if (path is None) == (preset is None):
        raise NmrError('give a plant file or a preset, not both or neither')
    values = {} if path is None else dict(read_parameters(path))
    name = preset if path is None else values.pop('preset', 'ideal')
    try:
        return params_from_preset(str(name), **values)
    except (TypeError, ValueError) as exc:
        raise NmrError(f'{path or "preset"}: {exc}') from None


def sibling_uncertainty(plant_path: str) -> Optional[Path]:
    """``<stem>.uncertainty.json`` next to the plant file, if it exists."""
    path = Path(plant_path)
    candidate = path.with_name(path.stem + '.uncertainty.json')
    return candidate if candidate.is_file() else None


def read_uncertainty(path) -> Dict[str, float]:
    """Field -> std (> 0 only) of an uncertainty JSON file; NmrError naming what is wrong."""
    try:
        data = json.loads(Path(path).read_text())
        entries = data['parameters']
        stds = {name: float(entry['std']) for name, entry in entries.items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise NmrError(f'{path}: not an uncertainty file '
                       f'({{"parameters": {{NAME: {{"value": v, "std": s}}}}}}): {exc}') from None
    unknown = sorted(set(stds) - set(NUMERIC))
    if unknown:
        raise NmrError(f'{path}: {unknown} are not numeric plant parameters; known: {sorted(NUMERIC)}')
    bad = sorted(name for name, std in stds.items() if not np.isfinite(std) or std < 0.0)
    if bad:
        raise NmrError(f'{path}: std of {bad} must be finite and >= 0')
    return {name: std for name, std in stds.items() if std > 0.0}


def default_spread(params: PlantParams, relative: float) -> Dict[str, float]:
    """Field -> std = ``relative`` x the nominal value, for the non-zero fields of the inner loop
    (its kind's own: the lag of 'first_order', the gains of 'pi')."""
    names = LOOP_FIELDS[params.inner_loop] + INNER_LOOP_FIELDS
    return {name: relative * abs(getattr(params, name)) for name in names
            if name in FIELDS and getattr(params, name) != 0.0 and relative > 0.0}


def draw_plants(params: PlantParams, stds: Dict[str, float], draws: int, seed: int) -> Dict[str, np.ndarray]:
    """Field -> (draws,) values: draw 0 nominal, the rest normal(nominal, std) clipped to the
    field's range; each field from its own stream (seed, crc32 of its name), so a field's
    draws do not depend on which other fields are uncertain."""
    if draws < 1:
        raise NmrError(f'--draws must be >= 1, got {draws}')
    out: Dict[str, np.ndarray] = {}
    for name in sorted(stds):
        rng = np.random.default_rng([seed, zlib.crc32(name.encode())])
        nominal = float(getattr(params, name))
        values = nominal + stds[name] * rng.standard_normal(draws)
        values[0] = nominal
        meta = FIELDS[name].metadata
        out[name] = np.clip(values, meta['low'], meta['high'])
    return out
