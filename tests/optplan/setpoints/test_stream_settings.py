"""The stream's settings (optplan/setpoints/stream_settings.py): validated at construction, loaded without
pymavlink, and the one place of the ``optplan stream`` defaults."""

import dataclasses
import json
import math
import subprocess
import sys

import pytest

from optplan.errors import InputError
from optplan.setpoints import MavlinkIds, StreamSettings
from optplan.setpoints.stream_settings import MAV_COMP_ID_MISSIONPLANNER


def test_settings_load_without_pymavlink():
    code = ("import sys, json\nfrom optplan.setpoints import StreamSettings, MavlinkIds\nStreamSettings().ids\n"
            "import optplan.cli.stream_cmd\nprint(json.dumps('pymavlink' in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) is False


def test_default_sender_is_a_ground_station():
    from pymavlink.dialects.v20 import common as m

    assert MAV_COMP_ID_MISSIONPLANNER == m.MAV_COMP_ID_MISSIONPLANNER
    assert StreamSettings().ids == MavlinkIds() == MavlinkIds(1, 1, 255, MAV_COMP_ID_MISSIONPLANNER)
    assert StreamSettings(target_system=3, source_component=7).ids == MavlinkIds(3, 1, 255, 7)
    assert MavlinkIds(target_system=2, target_component=9).target == (2, 9)


@pytest.mark.parametrize("key", ["target_system", "target_component", "source_system", "source_component"])
@pytest.mark.parametrize("bad", [-1, 256, 1.0, True, "1"])
def test_ids_are_mavlink_ids(key, bad):
    for cls, source in ((MavlinkIds, "MAVLink ids"), (StreamSettings, "stream settings")):
        with pytest.raises(InputError, match=f"{source}: {key} = .*must be a MAVLink id 0..255"):
            cls(**{key: bad})


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(StreamSettings) if f.type == "float"])
def test_every_time_and_rate_is_finite(field):
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(InputError, match=f"stream settings: {field} = "):
            StreamSettings(**{field: bad})


def test_settings_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        StreamSettings().hold_s = 1.0


def test_stream_command_defaults_are_the_settings():
    from optplan.cli import build_parser
    from optplan.cli.stream_cmd import SETTING_OPTIONS, _settings

    args = build_parser().parse_args(["stream", "x.json"])
    defaults = StreamSettings()
    for option, (field, _, _) in SETTING_OPTIONS.items():
        assert getattr(args, option[2:].replace("-", "_")) == getattr(defaults, field), option
    assert _settings(args) == defaults
    dry = build_parser().parse_args(["stream", "x.json", "--dry-run", "--preroll", "2", "--target-system", "4"])
    assert _settings(dry) == StreamSettings(wait_heartbeat_s=0.0, preroll_s=2.0, target_system=4)
    fields = {f.name for f in dataclasses.fields(StreamSettings)}
    assert {field for field, _, _ in SETTING_OPTIONS.values()} <= fields
