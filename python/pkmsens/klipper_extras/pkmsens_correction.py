# pkmsens full compensation of a delta printer, as a Klipper extras module.
#
# Written by pkmsens (BSD-3-Clause; https://github.com/pkmsens/pkmsens, docs/delta-printer.md).
# Standard library only: it imports neither pkmsens nor numpy.
#
# Install: copy this file to klippy/extras/, the grid file (pkmsens_correction.json) next to
# printer.cfg, add the section
#
#   [pkmsens_correction]
#   grid_file: pkmsens_correction.json
#   #enable: True
#   #max_segment: (the grid file's segment_length, mm)
#
# and restart Klipper. G-code: PKMSENS_CORRECTION reports the state; PKMSENS_CORRECTION ENABLE=0
# switches the correction off, ENABLE=1 on again; PKMSENS_CORRECTION X= Y= Z= prints the
# correction (mm) at that point.
#
# How it works: a move transform (gcode_move.set_move_transform, like skew_correction) between
# the G-code coordinates and the toolhead. A requested point p (what the G-code asks for, in the
# real printer's frame) is sent to the toolhead as p + c(p), where c is the correction that
# pkmsens computed from the calibrated model of the printer (the point the firmware must be told
# so that the real nozzle reaches p), stored on a 3-D grid and interpolated with tricubic
# Catmull-Rom splines. Moves are split into segments of at most max_segment mm so that the
# printed lines stay straight. get_position() inverts the correction by fixed-point iteration.
import json
import logging
import math
import os

FORMAT = "pkmsens-klipper-correction"
VERSION = 1
MAX_CORRECTION = 50.0  # mm: larger grid values mean a wrong file
MATCH_TOLERANCE = 1e-4  # mm and degrees: the firmware values the grid was computed for


class CorrectionGrid:
    """The correction c(p) (mm) on a regular grid, tricubic Catmull-Rom interpolation."""

    def __init__(self, data, source="grid"):
        def fail(msg):
            raise ValueError("%s: %s" % (source, msg))

        if not isinstance(data, dict) or data.get("format") != FORMAT:
            fail("not a pkmsens correction grid (format %r expected)" % (FORMAT,))
        if data.get("version") != VERSION:
            fail("grid version %r; this module reads version %d" % (data.get("version"), VERSION))
        try:
            origin = [float(v) for v in data["origin"]]
            step = float(data["step"])
            shape = [int(v) for v in data["shape"]]
            values = data["correction"]
            segment = float(data.get("segment_length", 5.0))
        except (KeyError, TypeError, ValueError) as exc:
            fail("missing or malformed field (%s)" % (exc,))
        if len(origin) != 3 or len(shape) != 3 or not all(math.isfinite(v) for v in origin):
            fail("origin and shape need 3 values each")
        if not (math.isfinite(step) and step > 0) or min(shape) < 4 or shape[0] * shape[1] * shape[2] > 10**7:
            fail("step must be > 0 and shape at least 4 nodes per axis")
        if not (math.isfinite(segment) and segment > 0):
            fail("segment_length must be > 0")
        if not isinstance(values, list) or len(values) != 3 * shape[0] * shape[1] * shape[2]:
            fail("correction must be a list of 3 * nx * ny * nz numbers")
        flat = []
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                fail("correction values must be numbers")
            v = float(v)
            if not (math.isfinite(v) and abs(v) <= MAX_CORRECTION):
                fail("correction value %r out of range (|c| <= %g mm)" % (v, MAX_CORRECTION))
            flat.append(v)
        self.values = flat
        self.origin = origin
        self.step = step
        self.inv = 1.0 / step
        self.shape = shape
        self.segment_length = segment
        self.firmware = data.get("firmware")
        # Strides of the flat list [ix][iy][iz][component] and the inner domain's bounds.
        self.sz = 3
        self.sy = 3 * shape[2]
        self.sx = 3 * shape[1] * shape[2]
        self.hi = [float(n - 2) for n in shape]

    def correction(self, x, y, z):
        """(cx, cy, cz) at (x, y, z) in mm; outside the grid, the value at the nearest point of it."""
        inv = self.inv
        o = self.origin
        hi = self.hi
        fx = (x - o[0]) * inv
        fy = (y - o[1]) * inv
        fz = (z - o[2]) * inv
        fx = 1.0 if fx < 1.0 else (hi[0] if fx > hi[0] else fx)
        fy = 1.0 if fy < 1.0 else (hi[1] if fy > hi[1] else fy)
        fz = 1.0 if fz < 1.0 else (hi[2] if fz > hi[2] else fz)
        ix = int(fx)
        iy = int(fy)
        iz = int(fz)
        if ix > hi[0] - 1.0:
            ix -= 1
        if iy > hi[1] - 1.0:
            iy -= 1
        if iz > hi[2] - 1.0:
            iz -= 1
        t = fx - ix
        wx = (
            ((-t + 2.0) * t - 1.0) * t * 0.5,
            ((3.0 * t - 5.0) * t * t + 2.0) * 0.5,
            ((-3.0 * t + 4.0) * t + 1.0) * t * 0.5,
            (t - 1.0) * t * t * 0.5,
        )
        t = fy - iy
        wy = (
            ((-t + 2.0) * t - 1.0) * t * 0.5,
            ((3.0 * t - 5.0) * t * t + 2.0) * 0.5,
            ((-3.0 * t + 4.0) * t + 1.0) * t * 0.5,
            (t - 1.0) * t * t * 0.5,
        )
        t = fz - iz
        w0 = ((-t + 2.0) * t - 1.0) * t * 0.5
        w1 = ((3.0 * t - 5.0) * t * t + 2.0) * 0.5
        w2 = ((-3.0 * t + 4.0) * t + 1.0) * t * 0.5
        w3 = (t - 1.0) * t * t * 0.5
        v = self.values
        sx = self.sx
        sy = self.sy
        base = (ix - 1) * sx + (iy - 1) * sy + (iz - 1) * 3
        cx = cy = cz = 0.0
        for a in wx:
            b0 = base
            ax = ay = az = 0.0
            for b in wy:
                k = b0
                ax += b * (w0 * v[k] + w1 * v[k + 3] + w2 * v[k + 6] + w3 * v[k + 9])
                ay += b * (w0 * v[k + 1] + w1 * v[k + 4] + w2 * v[k + 7] + w3 * v[k + 10])
                az += b * (w0 * v[k + 2] + w1 * v[k + 5] + w2 * v[k + 8] + w3 * v[k + 11])
                b0 += sy
            cx += a * ax
            cy += a * ay
            cz += a * az
            base += sx
        return cx, cy, cz

    def forward(self, pos):
        """The point to command for the requested pos (x, y, z, ...): p + c(p); other axes kept."""
        out = [float(v) for v in pos]
        cx, cy, cz = self.correction(out[0], out[1], out[2])
        out[0] += cx
        out[1] += cy
        out[2] += cz
        return out

    def inverse(self, pos, iterations=20, tolerance=1e-9):
        """The requested point whose command is pos: p = q - c(p) by fixed-point iteration."""
        out = [float(v) for v in pos]
        qx, qy, qz = out[0], out[1], out[2]
        x, y, z = qx, qy, qz
        for _ in range(iterations):
            cx, cy, cz = self.correction(x, y, z)
            nx, ny, nz = qx - cx, qy - cy, qz - cz
            done = abs(nx - x) + abs(ny - y) + abs(nz - z) < tolerance
            x, y, z = nx, ny, nz
            if done:
                break
        out[0], out[1], out[2] = x, y, z
        return out


def read_grid(path):
    """A CorrectionGrid from a pkmsens grid file (a regular JSON file)."""
    if os.path.islink(path) or not os.path.isfile(path):
        raise ValueError("%s: not a regular file" % (path,))
    if os.path.getsize(path) > 256 * 1024 * 1024:
        raise ValueError("%s: too large for a correction grid" % (path,))
    with open(path) as f:
        try:
            data = json.load(f)
        except ValueError as exc:
            raise ValueError("%s: not JSON (%s)" % (path, exc)) from None
    return CorrectionGrid(data, path)


class PkmsensCorrection:
    """The [pkmsens_correction] section: the move transform and its G-code command."""

    def __init__(self, config):
        self.printer = config.get_printer()
        self.name = config.get_name()
        path = os.path.expanduser(config.get("grid_file"))
        if not os.path.isabs(path):
            cfg_file = self.printer.get_start_args().get("config_file", "")
            path = os.path.join(os.path.dirname(os.path.abspath(cfg_file)), path)
        try:
            self.grid = read_grid(path)
        except (OSError, ValueError) as exc:
            raise config.error("[%s] grid_file: %s" % (self.name, exc)) from None
        self.enabled = config.getboolean("enable", True)
        self.max_segment = config.getfloat("max_segment", self.grid.segment_length, above=0.0)
        self.path = path
        self.next_transform = None
        self.last_position = None
        self.printer.register_event_handler("klippy:connect", self._handle_connect)
        gcode = self.printer.lookup_object("gcode")
        gcode.register_command("PKMSENS_CORRECTION", self.cmd_PKMSENS_CORRECTION, desc=self.cmd_PKMSENS_CORRECTION_help)

    def _check_firmware(self):
        fw = self.grid.firmware
        if not fw:
            return
        toolhead = self.printer.lookup_object("toolhead")
        kin = toolhead.get_kinematics()
        if not hasattr(kin, "get_calibration"):
            raise self.printer.config_error("[%s] is for delta printers (kinematics: delta)" % (self.name,))
        cal = kin.get_calibration()
        have = [cal.radius] + list(cal.angles) + list(cal.arms) + list(cal.endstops)
        want = [fw["delta_radius"]] + list(fw["angles"]) + list(fw["arm_lengths"]) + list(fw["position_endstops"])
        names = ["delta_radius"] + [
            "%s %s" % (t, k)
            for k in ("angle", "arm_length", "position_endstop")
            for t in ("stepper_a", "stepper_b", "stepper_c")
        ]
        bad = [
            "%s is %.6f, the grid was made for %.6f" % (n, h, w)
            for n, h, w in zip(names, have, want)
            if abs(h - w) > MATCH_TOLERANCE
        ]
        if bad:
            raise self.printer.config_error(
                "[%s] %s was computed for other firmware values: %s. Paste the values pkmsens gave, "
                "or write the module again for this config." % (self.name, self.path, "; ".join(bad))
            )

    def _handle_connect(self):
        self._check_firmware()
        gcode_move = self.printer.lookup_object("gcode_move")
        self.next_transform = gcode_move.set_move_transform(self, force=True)
        if self.printer.lookup_object("bed_mesh", None) is not None:
            logging.warning(
                "pkmsens_correction: a [bed_mesh] probed through the uncorrected kinematics "
                "contains the errors this module corrects; clear it (BED_MESH_CLEAR)"
            )

    # The move transform interface (gcode_move): get_position() and move(newpos, speed).
    def get_position(self):
        pos = self.next_transform.get_position()
        if self.enabled:
            pos = self.grid.inverse(pos)
        self.last_position = list(pos)
        return list(pos)

    def move(self, newpos, speed):
        if not self.enabled:
            self.last_position = list(newpos)
            self.next_transform.move(newpos, speed)
            return
        start = self.last_position
        if start is None:
            start = self.get_position()
        d = math.sqrt(sum((newpos[i] - start[i]) ** 2 for i in range(3)))
        n = int(math.ceil(d / self.max_segment)) if d > self.max_segment else 1
        forward = self.grid.forward
        for k in range(1, n):
            f = float(k) / n
            self.next_transform.move(forward([s + (e - s) * f for s, e in zip(start, newpos)]), speed)
        self.next_transform.move(forward(newpos), speed)
        self.last_position = list(newpos)

    def set_enabled(self, enabled):
        self.enabled = bool(enabled)
        self.last_position = None
        gcode_move = self.printer.lookup_object("gcode_move")
        gcode_move.reset_last_position()

    cmd_PKMSENS_CORRECTION_help = "Report or switch (ENABLE=0/1) the pkmsens compensation; X= Y= Z=: its value there"

    def cmd_PKMSENS_CORRECTION(self, gcmd):
        enable = gcmd.get_int("ENABLE", None, minval=0, maxval=1)
        if enable is not None:
            self.set_enabled(enable)
        g = self.grid
        point = [gcmd.get_float(axis, None) for axis in ("X", "Y", "Z")]
        if any(v is not None for v in point):
            if any(v is None for v in point):
                raise gcmd.error("PKMSENS_CORRECTION: give X, Y and Z together (mm)")
            c = g.correction(*point)
            gcmd.respond_info(
                "pkmsens correction at (%.3f, %.3f, %.3f): (%.4f, %.4f, %.4f) mm"
                % (point[0], point[1], point[2], c[0], c[1], c[2])
            )
            return
        gcmd.respond_info(
            "pkmsens correction: %s\ngrid %s: %d x %d x %d nodes, %.3f mm apart, from (%.1f, %.1f, %.1f) mm\n"
            "moves split into segments of at most %.3f mm"
            % (
                "enabled" if self.enabled else "disabled",
                self.path,
                g.shape[0],
                g.shape[1],
                g.shape[2],
                g.step,
                g.origin[0] + g.step,
                g.origin[1] + g.step,
                g.origin[2] + g.step,
                self.max_segment,
            )
        )

    def get_status(self, eventtime):
        return {"enabled": self.enabled, "grid_file": self.path, "max_segment": self.max_segment}


def load_config(config):
    return PkmsensCorrection(config)
