"""Stand-ins of the Klipper host objects an extras module talks to, written from the method names
and behaviour Klipper documents (docs/Code_Overview.md, klippy/extras/*: the ``printer``, its
``config`` sections, ``gcode``, ``gcode_move`` and ``toolhead`` objects). No Klipper code: just
enough to load pkmsens' module, send it moves and G-code commands, and record what reaches the
toolhead. Used by tests/python/test_klipper_module.py."""

from __future__ import annotations

_SENTINEL = object()


class ConfigError(Exception):
    """Klipper's configfile.error (printer.config_error, config.error)."""


class CommandError(Exception):
    """Klipper's gcode command error (gcmd.error)."""


class StandinConfig:
    """One config section: get/getfloat/getint/getboolean, get_printer, get_name."""

    error = ConfigError

    def __init__(self, printer, name, options):
        self.printer = printer
        self.name = name
        self.options = {k.lower(): str(v) for k, v in options.items()}

    def get_printer(self):
        return self.printer

    def get_name(self):
        return self.name

    def get(self, option, default=_SENTINEL):
        if option in self.options:
            return self.options[option]
        if default is _SENTINEL:
            raise ConfigError(f"Option '{option}' in section '{self.name}' must be specified")
        return default

    def _number(self, parse, option, default, minval=None, maxval=None, above=None, below=None):
        if option not in self.options:
            if default is _SENTINEL:
                raise ConfigError(f"Option '{option}' in section '{self.name}' must be specified")
            return default
        try:
            v = parse(self.options[option])
        except ValueError:
            raise ConfigError(f"Unable to parse option '{option}' in section '{self.name}'") from None
        if minval is not None and v < minval or maxval is not None and v > maxval:
            raise ConfigError(f"Option '{option}' in section '{self.name}' out of range")
        if above is not None and v <= above or below is not None and v >= below:
            raise ConfigError(f"Option '{option}' in section '{self.name}' out of range")
        return v

    def getfloat(self, option, default=_SENTINEL, minval=None, maxval=None, above=None, below=None):
        return self._number(float, option, default, minval, maxval, above, below)

    def getint(self, option, default=_SENTINEL, minval=None, maxval=None):
        return self._number(int, option, default, minval, maxval)

    def getboolean(self, option, default=_SENTINEL):
        if option not in self.options:
            if default is _SENTINEL:
                raise ConfigError(f"Option '{option}' in section '{self.name}' must be specified")
            return default
        text = self.options[option].strip().lower()
        if text in ("1", "yes", "true", "on"):
            return True
        if text in ("0", "no", "false", "off"):
            return False
        raise ConfigError(f"Unable to parse option '{option}' in section '{self.name}'")


class Calibration:
    """kin.get_calibration(): radius, angles, arms, endstops (Klipper's DeltaCalibration attributes)."""

    def __init__(self, radius, angles, arms, endstops):
        self.radius, self.angles, self.arms, self.endstops = radius, list(angles), list(arms), list(endstops)


class Kinematics:
    def __init__(self, calibration=None):
        self.calibration = calibration

    def get_calibration(self):
        return self.calibration


class Toolhead:
    """toolhead.get_position() / move(newpos, speed); records every move."""

    def __init__(self, position=(0.0, 0.0, 0.0, 0.0), kinematics=None):
        self.position = list(position)
        self.moves = []
        self.kinematics = kinematics or Kinematics()

    def get_position(self):
        return list(self.position)

    def move(self, newpos, speed):
        self.position = list(newpos)
        self.moves.append((list(newpos), speed))

    def get_kinematics(self):
        return self.kinematics


class GCodeMove:
    """gcode_move.set_move_transform(transform, force=False) returns the previous transform (the
    toolhead when there was none); reset_last_position() asks the transform for its position."""

    def __init__(self, printer):
        self.printer = printer
        self.move_transform = None
        self.last_position = None

    def set_move_transform(self, transform, force=False):
        if self.move_transform is not None and not force:
            raise self.printer.config_error("G-Code move transform already specified")
        old = self.move_transform
        if old is None:
            old = self.printer.lookup_object("toolhead", None)
        self.move_transform = transform
        return old

    def reset_last_position(self):
        if self.move_transform is not None:
            self.last_position = self.move_transform.get_position()

    def G1(self, pos, speed=100.0):
        """A G1 move (absolute coordinates) as gcode_move sends it: through the transform."""
        target = self.move_transform or self.printer.lookup_object("toolhead")
        target.move(list(pos), speed)
        self.last_position = list(pos)


class GCodeCommand:
    """gcmd.get/get_int/get_float/respond_info; parameters upper case, values as text."""

    error = CommandError

    def __init__(self, gcode, params):
        self.gcode = gcode
        self.params = {k.upper(): str(v) for k, v in params.items()}

    def get(self, name, default=_SENTINEL):
        if name in self.params:
            return self.params[name]
        if default is _SENTINEL:
            raise CommandError(f"Error on '{name}': missing")
        return default

    def _number(self, parse, name, default, minval=None, maxval=None):
        if name not in self.params:
            if default is _SENTINEL:
                raise CommandError(f"Error on '{name}': missing")
            return default
        try:
            v = parse(self.params[name])
        except ValueError:
            raise CommandError(f"Unable to parse '{name}'") from None
        if minval is not None and v < minval or maxval is not None and v > maxval:
            raise CommandError(f"Error on '{name}': out of range")
        return v

    def get_int(self, name, default=_SENTINEL, minval=None, maxval=None):
        return self._number(int, name, default, minval, maxval)

    def get_float(self, name, default=_SENTINEL, minval=None, maxval=None):
        return self._number(float, name, default, minval, maxval)

    def respond_info(self, msg, log=True):
        self.gcode.responses.append(msg)


class GCode:
    """gcode.register_command(name, func, desc=None) and a run(name, **params) to call one."""

    def __init__(self):
        self.commands = {}
        self.help = {}
        self.responses = []

    def register_command(self, cmd, func, when_not_ready=False, desc=None):
        if cmd in self.commands:
            raise ConfigError(f"gcode command {cmd} already registered")
        self.commands[cmd] = func
        self.help[cmd] = desc

    def respond_info(self, msg, log=True):
        self.responses.append(msg)

    def run(self, cmd, **params):
        self.commands[cmd](GCodeCommand(self, params))
        return self.responses[-1] if self.responses else None


class Printer:
    """printer.lookup_object(name, default), register_event_handler(event, callback),
    get_start_args(), config_error; send_event(event) calls the handlers (klippy:connect)."""

    config_error = ConfigError
    command_error = CommandError

    def __init__(self, config_file="/tmp/printer.cfg", toolhead=None):
        self.objects = {"gcode": GCode(), "toolhead": toolhead or Toolhead()}
        self.objects["gcode_move"] = GCodeMove(self)
        self.handlers = {}
        self.start_args = {"config_file": config_file}

    def lookup_object(self, name, default=_SENTINEL):
        if name in self.objects:
            return self.objects[name]
        if default is _SENTINEL:
            raise ConfigError(f"Unknown config object '{name}'")
        return default

    def register_event_handler(self, event, callback):
        self.handlers.setdefault(event, []).append(callback)

    def send_event(self, event, *args):
        return [cb(*args) for cb in self.handlers.get(event, [])]

    def get_start_args(self):
        return self.start_args

    def add_object(self, name, obj):
        self.objects[name] = obj
