"""The shape of a scenario file: every table and key, with types, ranges and defaults (SI units)."""

from __future__ import annotations

from rpsdt_cosim.scenario import transfer_tables as tables
from rpsdt_cosim.scenario.schema import Field, FreeTable, MapOf, Settings, Table
from rpsdt_cosim.scenario.specimen_tables import SPECIMEN_PARAMS

POSE_ROLES = ("x", "y", "z", "qw", "qx", "qy", "qz", "roll", "pitch", "yaw")
WRENCH_ROLES = ("fx", "fy", "fz", "mx", "my", "mz")
#: Input roles the master sets from the contact state (1/true at first touch, and while in contact).
FLAG_ROLES = ("contact_started", "in_contact")
#: Parameter roles: what a model's parameters mean, for the parts that need them beside the FMU (the
#: drop-rig reference takes the plate's mass, damping, gravity, start height and start velocity).
PARAMETER_ROLES = ("mass", "damping", "gravity", "z0", "v0")
#: Without a ``parameters`` table, the roles stand for these names where the FMU has them: the variables of
#: this project's plate model (models/droptest).
OUR_PLATE_NAMES = {"mass": "m", "damping": "c", "gravity": "g", "z0": "z0", "v0": "v0"}
#: The roles the drop-rig reference cannot do without (gravity and v0 default to 9.81 m/s2 and rest).
REFERENCE_PLATE_ROLES = ("mass", "damping", "z0")
#: The coordinates of B's own motion a stiffness input role refers to: ``k_<wrench role>_<coordinate>``.
STIFFNESS_COORDS = ("x", "y", "z", "rx", "ry", "rz")
COUPLING_SCHEMES = ("zoh", "predictor", "stiffness")
SHAPES = ("sphere", "box", "cylinder", "tennis_ball", "plate", "probe", "drogue")
SPECIMENS = tuple(SPECIMEN_PARAMS)
ROBOT_MODELS = ("kuka_kr5_sixx_r650", "abb_irb120")

SUBSTRUCTURE = Table(
    {
        "fmu": Field("str", doc="path of the .fmu file, relative to the scenario file"),
        "start": FreeTable("scalars"),  # a list for an FMI 3.0 array
        "outputs": FreeTable("str"),
        "inputs": FreeTable("str"),
        "record": Field("strs", default=[], doc="extra variables to record besides the mapped outputs"),
        "parameters": FreeTable("str"),  # parameter role -> FMU variable, see PARAMETER_ROLES
    }
)

BODY = Table(
    {
        "substructure": Field("str", default="", doc="the substructure whose outputs give this body's pose"),
        "fixed_pose": Field("floats", default=[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], length=7),
        "frame_offset": Field("floats", default=[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], length=7,
                              doc="body frame relative to the pose the substructure outputs"),
        "shape": Field("str", choices=SHAPES),
        "dimensions_m": Field("floats", default=[], positive=True),
        "geometry_offset": Field("floats", default=[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], length=7,
                                 doc="shape frame relative to the body frame"),
    }
)

ROBOT = Table(
    {
        "model": Field("str", choices=ROBOT_MODELS),
        "carries": Field("str", choices=("a", "b"), doc="which contact body's lab specimen it carries"),
        "base_pose_lab": Field("floats", default=[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], length=7),
        "tool_pose": Field("floats", default=[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], length=7,
                           doc="specimen frame relative to the robot flange"),
        "q_start_deg": Field("floats", default=[], doc="start joints; default: the model's home"),
        "payload_mass_kg": Field("float", default=0.0, min=0.0,
                                 doc="mass carried beyond the flange (specimen, adapter; the sensor's share)"),
        "payload_cg_m": Field("floats", default=[0.0, 0.0, 0.0], length=3,
                              doc="its centre of gravity in the specimen (TCP) frame"),
    }
)

# The transfer system's configuration tables: frozen dataclasses whose fields declare each key's type, unit,
# bounds and default (scenario/transfer_tables.py, scenario/specimen_tables.py; docs/configuration.md).
TRANSFER = Table(
    {
        "kind": Field("str", choices=("ideal", "emulated", "lab")),
        "method": Field("str", default="pseudodynamic", choices=("pseudodynamic", "realtime"),
                        doc="pseudodynamic (RPsDT, the default) or a real-time hybrid test (docs/realtime.md)"),
        "geometric_scale": Field("float", default=1.0, positive=True,
                                 doc="lab length / simulated length, 0.2 for the 1/5 AAR lab"),
        "force_scale": Field("float", default=1.0, positive=True,
                             doc="simulated force / measured force, 300 for AAR"),
        "orientation_profile": Field("str", default="linear", choices=("linear", "cubic")),
        "split": Field("str", default="b_moves", choices=("b_moves", "a_moves", "both"),
                       doc="how the relative pose is shared between the robots"),
        "sim_frame_in_lab": Field("floats", default=[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], length=7,
                                  doc="pose of body A's lab specimen frame at the start, in the lab"),
        "standoff_m": Field("float", default=0.005, min=0.0,
                            doc="re-entry standoff along the approach direction after a free phase"),
        "robots": MapOf(Table(ROBOT.fields), required=False),
        "specimen": Table(
            {
                "kind": Field("str", choices=SPECIMENS),
                "params": FreeTable(),  # read into SPECIMEN_PARAMS[kind] by load.py, once the kind is known
                "creep": Field("bool", default=True),
            }
        ),
        "sensor": Settings(tables.FtSensorParams),
        "controller": Settings(tables.ControllerSettings),
        "sslc": Settings(tables.SslcLimits),
        "realtime": Settings(tables.RealtimeSettings),
        "errors": Settings(tables.ErrorBudget),
        "lab": Settings(tables.LabOptions),
        "seed": Field("int", default=1, min=0),
    }
)

SCENARIO = Table(
    {
        "scenario": Table(
            {
                "name": Field("str"),
                "description": Field("str", default=""),
                "kind": Field("str", default="generic", doc="a module of rpsdt_cosim.kinds, checked by kinds.kind_for"),
            }
        ),
        "run": Table(
            {
                "stop_time_s": Field("float", positive=True),
                "start_time_s": Field("float", default=0.0, min=0.0),
                "record_every": Field("int", default=1, min=1,
                                      doc="record free-phase communication steps every n (steps longer "
                                          "than h_s, see steps.free_step_max_s, are always recorded)"),
                "max_pseudo_steps": Field("int", default=1_000_000, min=1),
                "checkpoint_every": Field("int", default=0, min=0,
                                          doc="write a checkpoint every n pseudosteps (0: never)"),
            }
        ),
        "steps": Table(
            {
                "h_s": Field("float", positive=True, doc="free-phase communication step, s"),
                "h_c": Field("float", positive=True, doc="contact-phase communication step (pseudostep), s"),
                "near_contact_m": Field("float", default=0.0, min=0.0),
                "free_step_max_s": Field("float", default=0.0, min=0.0,
                                         doc="longest adaptive free-phase step, s (0: fixed steps of h_s)"),
                "t_exc_s": Field("float", default=2.0, positive=True),
                "t_s_s": Field("float", default=1.0, min=0.0),
                "coupling": Field("str", default="zoh", choices=COUPLING_SCHEMES,
                                  doc="how the measured wrench is applied over a pseudostep (docs/coupling.md)"),
                "coupling_k0": Field("floats", default=[], length=None, min=0.0,
                                     doc="initial interface stiffness, diagonal of K in B's frame (6 values: "
                                         "N/m x3, N m/rad x3) for coupling = 'stiffness'; [] starts from 0"),
                "adaptive_h_c": Table(
                    {
                        "enabled": Field("bool", default=False),
                        "tolerance": Field("float", default=0.01, positive=True,
                                           doc="interface energy error per step / energy exchanged in it"),
                        "safety": Field("float", default=0.9, positive=True, max=1.0),
                        "h_c_min": Field("float", default=0.0, min=0.0, doc="smallest h_c, s (0: h_c / 8)"),
                        "h_c_max": Field("float", default=0.0, min=0.0, doc="largest h_c, s (0: h_c)"),
                        "max_increase": Field("float", default=2.0, min=1.0, doc="largest growth per step"),
                        "max_decrease": Field("float", default=0.25, positive=True, max=1.0,
                                              doc="largest cut per step (factor)"),
                        "grid_s": Field("float", default=0.0, min=0.0,
                                        doc="h_c is a whole multiple of this, s (0: h_c_min)"),
                    },
                    required=False,
                ),
            }
        ),
        # The name becomes the log topic /substructure/<name> and part of a temporary folder's name.
        "substructures": MapOf(SUBSTRUCTURE, min_items=1, names=(
            r"[A-Za-z_][A-Za-z0-9_-]*", "use letters, digits, '_' and '-' (starting with a letter or '_')")),
        # "<substructure>.<input role>" = "<substructure>.<output role>", applied before every step
        "connections": FreeTable("str"),
        "bodies": MapOf(BODY, min_items=2),
        "contact": Table(
            {
                "body_a": Field("str"),
                "body_b": Field("str", doc="the body whose substructure receives the measured wrench"),
                "reaction_on_a": Field("bool", default=False,
                                       doc="also feed the opposite wrench to body A's substructure"),
            }
        ),
        "transfer": TRANSFER,
        "outputs": Table(
            {
                "figures": Field("bool", default=True),
                "reference_experiment": Field("bool", default=False),
                "reference": Field("str", default="",
                                   doc="a measured plate trajectory (CSV: time_s, plate_height_m), relative "
                                       "to the scenario, used instead of the drop-rig model"),
            },
            required=False,
        ),
    }
)
