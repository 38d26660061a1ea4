"""Named parameter sets beside the thesis' Tables 1-3 (parameters.py): FMU start values by
instance, each value with its source. A scenario selects one with [scenario] parameter_set
(also --set scenario.parameter_set=...); its own values and --set win over the set's.

    table2       the thesis' values (nothing changed)
    typical_car  a passenger car whose steering feel lies inside the published ranges of the ISO
                 13674-1 weave (docs/results.md, "Where Table 2 sits"): Table 2's car with a
                 realistic rack-force ratio, steering ratio, rack friction and understeer
    eps_car      the typical car's chassis with an electric power steering (nms_models/steering.py):
                 torsion bar, the shipped boost curve scenarios/eps_car_boost.csv, assist motor,
                 Coulomb friction in column and rack instead of the typical car's viscous rack
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class ParameterSet:
    description: str
    values: dict = field(default_factory=dict)       # instance -> {parameter: value}
    sources: dict = field(default_factory=dict)      # "instance.parameter" -> why this value


PARAMETER_SETS = {
    "table2": ParameterSet("the thesis' Tables 1-3"),
    "typical_car": ParameterSet(
        "a passenger car with the steering feel of the published weave ranges",
        values={"steering": {"e": 3.0, "i_sw": 17.0, "b_r": 60000.0, "K_assist": 0.5},
                "vehicle": {"C_f": 80000.0, "C_r": 120000.0}},
        sources={
            "steering.e": "tyre lateral force / rack force = steering arm / (pneumatic + mechanical trail): "
                          "an arm of 0.12-0.15 m and a trail of 0.03-0.06 m give 2-5 (Gillespie, Fundamentals "
                          "of Vehicle Dynamics, 1992, ch. 8; Pacejka, Tyre and Vehicle Dynamics, 2012, ch. 1); "
                          "Table 2's 100 makes the rack force, and with it the steering torque, 30 times too small",
            "steering.i_sw": "overall steering ratio of passenger cars 15-20 (Gillespie, ch. 8)",
            "steering.b_r": "rack friction of a passenger-car rack of 100-300 N as an equivalent viscous damping at "
                            "weave rates (60000 N s/m x the 3 mm/s peak rack speed of the 0.2 g weave = 190 N; at the rates of a lane change it overstates the friction): the only hysteresis our linear "
                            "steering model can have; it sets the torque at 0 g",
            "steering.K_assist": "a low on-centre assist of electric power steering (the boost curve is flat "
                                 "around zero torque)",
            "vehicle.C_f": "front and rear cornering stiffness for an understeer gradient of about 2 deg/g "
                           "(passenger cars 1-5 deg/g, Gillespie, ch. 6) at Table 2's mass and axle loads",
            "vehicle.C_r": "see vehicle.C_f",
        }),
    "eps_car": ParameterSet(
        "a passenger car with electric power steering: torsion bar, boost curve, motor, friction",
        values={"steering": {"steering_model": "eps", "boost_curve": "eps_car_boost.csv",
                             "e": 3.0, "i_sw": 17.0, "k_s": 115.0, "J_motor": 0.05, "tau_assist": 0.001,
                             "T_fric_column": 0.2, "a_presl_column": 0.0035,
                             "F_fric_rack": 200.0, "x_presl_rack": 1e-4},
                "vehicle": {"C_f": 80000.0, "C_r": 120000.0}},
        sources={
            "steering.steering_model": "electric power steering, the assist of today's passenger cars",
            "steering.boost_curve": "scenarios/eps_car_boost.csv (a file of the scenarios folder): a column-EPS "
                                    "boost curve of the usual shape, flat on centre (gain 0.8 at 100 km/h, 3 when "
                                    "parking) up to a knee of 1-2.5 Nm of torsion-bar torque, steeper beyond, "
                                    "falling with speed, at most 60 Nm at the pinion (a motor of about 4 Nm behind "
                                    "a worm gear of about 16); our example, not a measured car's",
            "steering.e": "as typical_car: steering arm over trail, 2-5 (Gillespie, 1992, ch. 8)",
            "steering.i_sw": "as typical_car: overall ratio of passenger cars 15-20 (Gillespie, ch. 8)",
            "steering.k_s": "torsion bar of 2 Nm/deg, within the 1.5-3 Nm/deg of EPS torsion bars; the column's "
                            "other compliances are stiffer and lumped in it",
            "steering.J_motor": "an assist motor rotor of about 2e-4 kg m^2 behind a worm gear of about 16, at the "
                                "pinion (0.05 kg m^2, 550 kg of rack mass): the inertia a column EPS adds",
            "steering.tau_assist": "1 ms: the assist torque's lag behind the torsion-bar torque (current control of "
                                   "about 1 kHz and the torque sensor's filter); at 5 ms a boost gain beyond 1 makes "
                                   "the torsion-bar mode (10-20 Hz, wheel against pinion and motor) unstable, the "
                                   "instability real EPS controllers compensate (tests/nms_models/test_steering_eps.py)",
            "steering.T_fric_column": "0.2 Nm of upper-column friction (bearings, seals) felt at the wheel "
                                      "unassisted; presliding angle 0.2 deg",
            "steering.a_presl_column": "see steering.T_fric_column",
            "steering.F_fric_rack": "200 N of rack, pinion and worm-gear friction, inside the 100-300 N of a "
                                    "passenger-car rack (typical_car's b_r source); presliding travel 0.1 mm; the "
                                    "assist carries part of it, as in a car",
            "steering.x_presl_rack": "see steering.F_fric_rack",
            "vehicle.C_f": "as typical_car: about 2 deg/g of tyre understeer (Gillespie, ch. 6)",
            "vehicle.C_r": "see vehicle.C_f",
        }),
}
