"""bmo3d view: the command is registered and checks its flags."""

from __future__ import annotations

import pytest


def test_view_command_is_registered_and_checks_its_flags():
    from bmo3d.cli.app import build_parser, main

    args = build_parser().parse_args(["view", "bflybot_one_lamp", "--port", "0", "--set", "bmo.step_size=0.05"])
    assert args.func.__name__ == "view" and args.host == "127.0.0.1" and args.overrides == ["bmo.step_size=0.05"]
    with pytest.raises(SystemExit) as exc:  # argparse's own refusal: one line, exit status 2
        main(["view", "bflybot_one_lamp", "--port", "70000"])
    assert exc.value.code == 2
