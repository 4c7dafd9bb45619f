"""The localiser's numbers, in one typed, documented place (SI units: metres, radians, seconds).

Names follow nav2's AMCL where the idea is the same (``sigma_hit``, ``z_hit``, ``z_rand``,
``alpha1..4`` become ``trans_per_trans`` ... here, spelled out). Defaults were chosen for the
NAO's two 60-degree chest sonars and its walk engine; ``docs/localisation.md`` says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from bt_nao.errors import is_finite_number

# m: a sonar that ranges no farther than this sees most walls from stands (``wall_stand_lines``)
STAND_LINE_RANGE = 1.0


@dataclass(frozen=True)
class LocalisationConfig:
    """Every tuning number of ``bt_nao.localisation`` (see the module docstring)."""

    # -- the particle set --------------------------------------------------------------------
    particles: int = 60
    # Resample when the effective sample size falls below this fraction of the particles.
    resample_fraction: float = 0.5

    # -- motion model (see motion.py) -----------------------------------------------------------
    # A walk engine's error is mostly systematic within one command (a whole walk comes out a
    # few percent long or short), so each particle draws its own scale error for every motion
    # command, 1 sigma:
    trans_per_command: float = 0.02  # relative distance error of one walk
    rot_per_command: float = 0.03  # relative turn error of one turn (heading from odometry only)
    drift_per_command: float = 0.01  # rad per m walked, heading creep of one walk (odometry only)
    # ... plus a random walk that grows with the square root of the motion:
    trans_per_sqrt_m: float = 0.004  # m per sqrt(m), along and across the walk
    rot_per_sqrt_rad: float = 0.005  # rad per sqrt(rad turned), heading from odometry only
    # Heading from the gyro: a random walk per sqrt(s) of motion (its noise and what is left of
    # its bias; 2e-4 rad/sqrt(s) is 0.1 degree after 100 s of motion).
    gyro_rot_per_sqrt_second: float = 2e-4
    # The gyro bias is learnt while the robot stands (it cannot be turning then): an exponential
    # average of the yaw rate with this time constant (s) of standing.
    gyro_bias_tau: float = 20.0
    # Before its first move a robot stands this long (s) so the gyro's bias is known (a NAO's
    # inertial unit needs the same at boot); a body without a gyro does not wait.
    calibration_time: float = 60.0
    # What standing leaves unknown of the bias can be a state of every particle (the sonar then
    # selects the particles whose heading stays true), drawn with this 1 sigma (rad/s) and
    # walking with ``bias_walk`` (rad/s per sqrt(s) of motion). Off by default: a 60-degree cone
    # ranges the nearest reflector whatever its bearing, so a few degrees of heading barely
    # change what it reads, and a map the robots made themselves then pulls the heading along
    # with its own errors (measured: docs/localisation.md).
    bias_sigma: float = 0.0
    bias_walk: float = 0.0

    # -- sensor model: a cone-aware beam model (see sonar_model.py) ----------------------------
    # The measured nearest echo against the range to the nearest mapped obstacle in the cone: a
    # Gaussian of sigma_hit (the sonar's own error and the map's), a uniform floor z_rand, and
    # z_short for an echo well short of the map (a teammate, an obstacle not mapped yet).
    sigma_hit: float = 0.03
    z_hit: float = 0.8
    z_rand: float = 0.1
    z_short: float = 0.1
    # ... and at least z_far for an echo well beyond the map's nearest obstacle in the cone (the
    # robots' own obstacle marks are conservative: some stand in front of what the sonar saw).
    z_far: float = 0.4
    # Rays marched across each cone, and the sphere-tracing steps along each.
    cone_rays: int = 9
    trace_steps: int = 14
    # Echoes farther than this are not used (the cone widens with range, and so does the error).
    max_range: float = 2.0
    # Consecutive sonar readings of one scene are not independent: each reading's likelihood is
    # raised to this power (amcl's "beam skip"/tempering idea).
    tempering: float = 0.5
    # The likelihood field: cells of this size (m), distances capped at ``field_cap`` (m).
    field_resolution: float = 0.02
    field_cap: float = 0.30

    # -- when to correct -----------------------------------------------------------------------
    # A sonar reading is used when the robot moved at least this much since the last one used
    # (or when it has just stopped), so standing still does not make the filter overconfident.
    min_travel: float = 0.04
    min_rotation: float = math.radians(4.0)
    # At least this many H cells (in the field window the reading sees) before correcting.
    min_obstacle_cells: int = 10

    # -- heading from the walls (``walls.WallAligned``) ---------------------------------------
    # Wall directions repeat every this much (rad): pi/2 for rooms whose walls meet at right
    # angles (a learnt direction stands for all four), pi for any room.
    wall_period: float = math.pi / 2
    # One transducer's readings of one walk make a line while the gyro's yaw stays within
    # ``wall_max_turn`` of the walk's start, each echo within ``wall_max_range`` and within
    # ``wall_jump`` of the previous one (else another reflector: a new line begins) ...
    wall_max_turn: float = math.radians(0.5)
    wall_max_range: float = 1.5
    wall_jump: float = 0.05
    # ... a reading off the line (a spurious or missing echo) is skipped, up to this many in a row.
    wall_max_misses: int = 2
    # ... and it is used when it holds ``wall_min_readings`` readings over ``wall_min_span`` m
    # with a least-squares residual of at most ``wall_max_residual`` m (a straight wall seen by a
    # sonar of about 1 cm error; ``for_errors`` widens it for a noisier one), the sonar's error
    # taken as at least ``wall_range_sigma`` m (``for_errors``: at least the sonar's own sigma).
    wall_min_readings: int = 30
    wall_min_span: float = 0.5
    wall_max_residual: float = 0.015
    wall_range_sigma: float = 0.01
    # A real wall is not a perfect line (a skirting board, a door frame, a floor plan's 1 cm
    # jogs): it strays from one by about this much (m) over a piece, which errs the piece's
    # slope by up to 1.5 x this / the piece's span, whatever the number of readings.
    wall_roughness: float = 0.005
    # A wall direction measured to worse than this (1 sigma, rad) is not used.
    wall_max_sigma: float = math.radians(1.0)
    # ... and one that is used is taken as no better than this (1 sigma, rad, added to the
    # fit's own): measured against the truth on whole runs, the directions err by 0.4-0.9 degree
    # where the fits claim 0.2-0.3 (a wall is not a perfect line, a walk not a perfect one).
    wall_direction_floor: float = math.radians(0.5)
    # With this above 0 (1 sigma, rad) each wall line has its own direction, its bend from the
    # room's learnt one (a state per line, this prior, in place of the floor above for the walls
    # seen on a line): a wall seen again measures the heading against its own direction, and its
    # line lies along it (``rho - bend x`` metres along). 0.5 degree with ``wall_bias_walk``
    # 2e-6, on 78 default-noise runs (13 rooms x seeds 0-5): the worst false-free 2.46 -> 1.40 %
    # (1.26 -> 1.02 on seeds 0-2), all three figures in 73 of 78 as before; the position's
    # median 3.3 -> 3.4 cm. Alone, with the bias walking at 5e-6, the worst run was 2.48 %
    # (docs/localisation.md, "A wall has its own direction").
    wall_line_direction_sigma: float = math.radians(0.5)
    # The heading's error grows by this (rad per sqrt(s) of motion) in the walls' filter, beside
    # what the bias error integrates. Measured against the truth between two wall corrections on
    # whole runs (default noise, bias learnt only while standing): 3.5e-4 to 1.5e-3 rad per
    # sqrt(s) of run time (the generated rooms low, the HouseExpo plans high). With the bias a
    # state of the filter 3e-4 was tried: within the runs' spread, but house0's coverage fell;
    # with one filter for heading and position 5e-4: position median 2.9 cm (3.3 cm at 1e-3),
    # but the worst run's false-free 4.18 % (2.03 %), which short pieces of a HouseExpo wall's
    # 1 cm steps measured wrong; with ``wall_roughness`` 5e-4 is kept (docs/localisation.md).
    wall_heading_walk: float = 5e-4
    # Once the calibration stand is over the walls' filter holds the gyro's bias: what the stand
    # left unknown of it (1 sigma, rad/s; noise / sqrt(2 x gyro_bias_tau) is 2.8e-5 for the
    # default simulated gyro) and how it walks (rad/s per sqrt(s); 1.9e-6 simulated). 5e-6 took
    # the bias to walk 2.7 times as fast as the gyro's: a survey's few standing ticks then
    # outweighed the calibration (a 2.3 degree heading traced on gen:multi:1 seed 2, with bends).
    wall_bias_sigma: float = 4e-5
    wall_bias_walk: float = 2e-6
    # A measured direction within this many sigmas (and at least ``wall_gate_floor`` rad) of a
    # known one corrects the heading; else it is a new direction.
    wall_gate: float = 3.0
    wall_gate_floor: float = math.radians(4.0)
    # A room's walls meet at right angles only roughly (a floor plan's walls differ from square by
    # up to about 1 degree): with this prior (1 sigma, rad) above 0, a wall seen at 90 degrees
    # from the facing a direction was learnt on measures that direction plus an unknown skew, a
    # state of the filter, so the first such wall learns the skew instead of turning the heading.
    # Off (0: walls meet exactly at right angles) by default: at 1 degree, on the 39 runs at the
    # default noise, the HouseExpo plans got truer (house0's two runs over 1 % false-free went
    # under it) but the generated rooms, whose walls are exactly square, lost heading from their
    # perpendicular walls (three gen:multi runs went over 1 %); at 0.5 degree the worst run was
    # worse still (2.50 %; docs/localisation.md).
    wall_square_sigma: float = 0.0
    # The odometry's distance scale (true / reported), learnt from walls walked toward: its
    # prior sigma (a state of the walls' filter: until a wall ahead measures it, the position's
    # sigma along a walk grows by this much of the distance), and how far from the estimate a
    # measured scale may be (else not used).
    # One walk's measured scale is taken as no better than ``wall_scale_floor`` (1 sigma): the
    # surface walked toward may be a box face or a corner the direction does not describe.
    wall_scale_sigma: float = 0.03
    wall_scale_gate: float = 0.02
    wall_scale_floor: float = 0.01
    # Wall lines, for position: a piece is matched to a learnt direction whose expected range
    # slope is within ``wall_line_slope_tolerance`` (or 3 sigmas) of its own; its offset is
    # measured to no better than ``wall_line_sigma`` (m); a line within ``wall_line_gate``
    # sigmas (and at least ``wall_line_gate_floor`` m) of a known line of the same normal
    # corrects the position, else it is a new line.
    wall_line_slope_tolerance: float = 0.03
    wall_line_sigma: float = 0.01
    wall_line_gate: float = 3.0
    wall_line_gate_floor: float = 0.05
    # ... and within this distance (m) along the line of where the known line was seen: a wall
    # is a segment, and an uncertain robot in another room would else take a parallel wall
    # there for it (a 34 cm jump traced on gen:multi:0 seed 1, default noise, after 10 m walked)
    wall_line_reach: float = 1.0
    # A line measures the position along its normal; through the position's own covariance (a
    # long diagonal walk ties x to y) an update may move it across too. Its variance is raised
    # so that no update moves the position more than this many times its innovation (0: no
    # limit): a 4 cm line innovation moved the estimate 22 cm across after a 7 m trip (true
    # error 6 -> 27 cm, house1451 seed 0, default noise, the teammates' lines on). On the 78
    # runs at the default level: pose max 16.6 -> 13.2 cm, false-free max 1.23 -> 1.22 %, the
    # coverage's minimum the same (docs/benchmarks.md, "A line moves the position at most twice
    # its innovation"). Not where each walk errs on its own (``for_errors``): at the ``nao``
    # level (5 % per walk) it changed 7 of the 24 runs, 5 for the worse (false-free median 3.30
    # -> 3.67 %, max 7.86 -> 8.43 %).
    wall_line_lever: float = 2.0
    # A standing robot's echoes range a known line whose normal lies inside the cone by at least
    # ``wall_stand_margin`` rad, from at least ``wall_stand_readings`` echoes of one stand.
    wall_stand_margin: float = math.radians(5.0)
    wall_stand_readings: int = 3
    # A stand's range teaches the distance scale only while it is within this many sigmas of
    # its prediction (0: never): one further off is likelier a wrong line than a wrong scale, and
    # through the scale's tie to the whole run's displacement it would move the other axis too.
    wall_stand_scale_gate: float = 2.0
    # With this on, a stand facing a wall no known line describes there (its normal a learnt
    # direction's facing inside the cone) makes a new line, as a walk beside it would. On for a
    # sonar of short range (``for_errors``: at most ``STAND_LINE_RANGE``): at the V6 sonar's
    # 0.8 m most walls are seen from stands (surveys, a walk's end), not walked past, and at the
    # ``nao`` level stand lines took false-free from 4.45 to 3.30 % (median of 24 runs). Off for
    # the 3 m sonar: there a stand's echo comes from up to 1.5 m (``wall_max_range``), where a
    # box or a corner in the wide cone passes for the wall more often, and on the 78 runs at the
    # default level the worst false-free went 1.23 -> 2.88 % (docs/localisation.md).
    wall_stand_lines: bool = False
    # The teammates' wall directions and lines (``WallAligned.hear_direction``, ``hear_line``):
    # the room's walls have one set of directions and one place in the shared map frame, so a
    # robot that learnt them late, its heading already off by then, fuses a teammate's (learnt
    # earlier, with a truer heading) into its own and its heading moves with them, and a line
    # two robots drew is fused by their variances. A teammate's direction sigma is taken as at
    # least ``wall_share_floor`` (rad), a line's as at least ``wall_line_sigma``. On: on the 78
    # runs at the default level (docs/benchmarks.md, "The teammates' walls, on"), every run met
    # false-free <= 1 % and coverage >= 0.95 (max 0.63 %, min 0.951; without sharing 76 and 76,
    # max 1.22 %, min 0.932) and the pose's median went 3.2 -> 2.5 cm; at ``nao`` (24 runs)
    # within the seeds' spread. Off with exact sensors.
    wall_share: bool = True
    # ... and their lines too (``WallAligned.shared_lines``), with ``wall_share``.
    wall_share_lines: bool = True
    wall_share_floor: float = math.radians(0.1)

    # -- marks under uncertainty ---------------------------------------------------------------
    # Sonar-proven free distances (where free space meets an echo) shrink by this many position
    # standard deviations, by at most ``mark_limit`` (m).
    mark_sigmas: float = 2.0
    mark_limit: float = 0.025

    @classmethod
    def exact_sensors(cls, **overrides: float | bool) -> LocalisationConfig:
        """The model of a body whose odometry and gyro are exact (a simulation with noise off):
        no motion noise, so nothing shrinks the marks, and no calibration stand."""
        exact = {"trans_per_command": 0.0, "rot_per_command": 0.0, "drift_per_command": 0.0,
                 "trans_per_sqrt_m": 0.0, "rot_per_sqrt_rad": 0.0, "gyro_rot_per_sqrt_second": 0.0,
                 "calibration_time": 0.0, "wall_heading_walk": 0.0, "wall_scale_sigma": 0.0,
                 "wall_bias_sigma": 0.0, "wall_bias_walk": 0.0,
                 "wall_line_direction_sigma": 0.0,
                 "wall_share": False}  # a heading that cannot err has nothing to learn from a teammate's walls
        return cls(**{**exact, **overrides})

    @classmethod
    def for_sensors(cls, exact: bool, sonar_range: float = math.inf) -> LocalisationConfig:
        """The model of a body whose odometry and gyro are exact (``exact_sensors``) or not (the
        defaults, with stands making lines for a sonar ranging ``sonar_range`` m or less than
        ``STAND_LINE_RANGE``): a simulation with its noise off or on, a real robot."""
        return cls.exact_sensors() if exact else cls(wall_stand_lines=sonar_range <= STAND_LINE_RANGE)

    @classmethod
    def for_errors(cls, *, sonar_sigma: float, walk_sigma: float, turn_sigma: float,
                   sonar_range: float = math.inf) -> LocalisationConfig:
        """The defaults for a body whose sonar errs by ``sonar_sigma`` m and ranges
        ``sonar_range`` m, and whose walk engine errs by ``walk_sigma`` of each walk and
        ``turn_sigma`` of each turn (1 sigma): a line through a noisier sonar's readings of a
        wall is less straight and each reading no better than the sonar (where that is worse
        than the defaults assume), each walk's own error is the body's, no more and no less (a
        model that expects more lets one odd wall reading move the estimate by a whole walk's
        worth; one that expects less refuses the corrections a sloppy walk needs), a sonar of
        short range makes lines from stands (``wall_stand_lines``), and where each walk errs on
        its own (``walk_sigma`` above 0) the position's x-y tie along a walk is that error's,
        real, so no ``wall_line_lever`` limits what a line moves."""
        base = cls.for_sensors(exact=False, sonar_range=sonar_range)
        return replace(base, wall_max_residual=max(base.wall_max_residual, 1.5 * sonar_sigma),
                       wall_range_sigma=max(base.wall_range_sigma, sonar_sigma),
                       trans_per_command=walk_sigma,
                       rot_per_command=max(base.rot_per_command, turn_sigma),
                       wall_line_lever=0.0 if walk_sigma > 0 else base.wall_line_lever)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type in (bool, "bool"):
                if not isinstance(value, bool):
                    raise ValueError(f"LocalisationConfig.{f.name}: must be True or False, got {value!r}")
            elif not is_finite_number(value) or value < 0:
                raise ValueError(f"LocalisationConfig.{f.name}: must be a finite number >= 0, got {value!r}")
        if self.particles < 1:
            raise ValueError("LocalisationConfig.particles: must be >= 1")
        if self.field_resolution <= 0 or self.sigma_hit <= 0 or self.cone_rays < 2:
            raise ValueError("LocalisationConfig: field_resolution and sigma_hit must be > 0, cone_rays >= 2")
