"""The bridge's settings (``ardusub.*``, ``thrusters.<name>.channel``), validated as a whole.

The values come from the parameter schema (param_schema.ARDUSUB_PARAMS); this module adds
what the schema cannot check alone: which thrusters are driven, on distinct outputs, by an
ESC pulse map, and that the signing key file holds a key. No rclpy import.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ..vehicle.config import SystemConfig
from ..vehicle.param_schema import ARDUSUB_PARAMS, thruster_param
from ..vehicle.param_spec import ConfigError, read_param

MAX_CHANNEL = 16
_HEX_KEY = re.compile(r'^[0-9a-fA-F]{64}$')


@dataclass(frozen=True)
class Output:
    """One driven thruster: its name, autopilot output (1..16) and pulse range (us)."""

    name: str
    channel: int
    neutral: int
    low: int  # the whole pulses within the pwm range
    high: int
    pwm_low: float  # the pwm range itself
    pwm_high: float
    forward_above: bool  # pwm.forward above pwm.neutral (False: a reversed thruster)

    def admits(self, pulse: float) -> bool:
        return math.isfinite(pulse) and self.pwm_low <= pulse <= self.pwm_high

    def pulse(self, value: float) -> int:
        """An admitted pulse as the whole microseconds sent (within the range)."""
        return min(max(int(round(value)), self.low), self.high)


@dataclass(frozen=True)
class BridgeSettings:
    url: str
    baud: int
    system_id: int
    component_id: int
    target_system: int
    rate: float
    require_armed: bool
    configure_outputs: bool
    signing_key: bytes | None
    link_timeout: float
    param_timeout: float
    stop_timeout: float
    telemetry_rate: float
    restore_dir: Path
    command_timeout: float
    outputs: tuple[Output, ...]

    @property
    def period(self) -> float:
        return 1.0 / self.rate


def ardusub_keys(names) -> list[tuple[str, Any]]:
    """(full name, spec) of the bridge's parameters for these thruster names."""
    out = []
    for prefix, spec in ARDUSUB_PARAMS:
        if '<name>' in prefix:
            out += [(prefix.replace('<name>', n) + spec.name, spec) for n in names]
        else:
            out.append((prefix + spec.name, spec))
    return out


def read_signing_key(path: str) -> bytes | None:
    """The 32-byte key of a signing key file (64 hex digits, or a passphrase whose SHA-256
    is the key); None for no file; ConfigError naming the parameter otherwise."""
    if not path:
        return None
    key = 'ardusub.signing_key_file'
    try:
        text = Path(path).expanduser().read_text(encoding='utf-8').strip()
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(key, f"cannot read '{path}': {getattr(err, 'strerror', None) or err}"
                          ) from None
    if not text:
        raise ConfigError(key, f"'{path}' is empty: it must hold the key (64 hex digits) or "
                               'a passphrase')
    if _HEX_KEY.match(text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode('utf-8')).digest()


def default_restore_dir(environ=os.environ) -> Path:
    home = environ.get('ROS_HOME') or str(Path.home() / '.ros')
    return Path(home) / 'sauvim_thrusters'


def read_settings(params: Mapping[str, Any], cfg: SystemConfig,
                  environ=os.environ) -> BridgeSettings:
    """The validated settings from flat parameter values; ConfigError names the field."""
    v = {key: read_param(params, key, spec) for key, spec in ardusub_keys(cfg.names)}
    outputs = []
    users: dict[int, str] = {}
    for t in cfg.thrusters:
        key = thruster_param(t.name, 'channel')
        channel = v[key]
        if channel == 0:
            continue
        if t.esc is None:
            raise ConfigError(key, f"'{t.name}' has no ESC pulse map (model: esc): the "
                                   'bridge sends pulse widths')
        if channel in users:
            raise ConfigError(key, f'output {channel} is already the channel of '
                                   f"'{users[channel]}'")
        users[channel] = t.name
        pwm = t.esc.pwm
        low, high = sorted((pwm.forward, pwm.reverse))
        outputs.append(Output(t.name, channel, int(round(pwm.neutral)), math.ceil(low),
                              math.floor(high), low, high, pwm.forward > pwm.neutral))
    if not outputs:
        raise ConfigError('thrusters.<name>.channel', 'no thruster has an autopilot output '
                                                      f'(1..{MAX_CHANNEL}): nothing to drive')
    url = v['ardusub.url'].strip()
    if not url:
        raise ConfigError('ardusub.url', 'must not be empty')
    restore = v['ardusub.restore_dir']
    return BridgeSettings(
        url=url, baud=v['ardusub.baud'], system_id=v['ardusub.system_id'],
        component_id=v['ardusub.component_id'], target_system=v['ardusub.target_system'],
        rate=v['ardusub.rate'], require_armed=v['ardusub.require_armed'],
        configure_outputs=v['ardusub.configure_outputs'],
        signing_key=read_signing_key(v['ardusub.signing_key_file']),
        link_timeout=v['ardusub.link_timeout'], param_timeout=v['ardusub.param_timeout'],
        stop_timeout=v['ardusub.stop_timeout'], telemetry_rate=v['ardusub.telemetry_rate'],
        restore_dir=Path(restore).expanduser() if restore else default_restore_dir(environ),
        command_timeout=cfg.command_timeout, outputs=tuple(outputs))
