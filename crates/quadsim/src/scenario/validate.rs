//! Validation: the file's shape becomes a [`Scenario`], every value and combination checked,
//! errors naming the key and its line.

use std::path::Path;

use super::file::{
    ControllerT, EstimatorT, File, InitialT, MissionT, NoiseT, SensorsT, SolverT, VehicleT, WindT,
};
use std::sync::Arc;

use super::controllers::{AltitudeSpec, CrazyfliePidSpec, GeometricSpec, PlanarSpec};
use super::{
    Fidelity, FlightController, Model3d, ModelChoice, ModelKind, Plan, Scenario, ScenarioError,
};
use super::{MAX_DISTANCE, MAX_DURATION, MAX_NAME, MAX_STEPS};
use crate::control::crazyflie::{CascadeRate, CrazyfliePidGains, ATTITUDE_RATE, PWM_MAX};
use crate::control::{AltitudeGains, GeometricGains, PlanarGains, Timing};
use crate::display::num;
use crate::estimate::complementary::ComplementarySpec;
use crate::estimate::ekf::EkfSpec;
use crate::estimate::EstimatorSpec;
use crate::model::quad3d::{MOTORS, QUAT};
use crate::model::{Ground, Layout, Vehicle};
use crate::ode::{AbsTol, Ode45Options};
use crate::reference::{FlightMode, Reference, Schedule, Segment, ThrustRatios, Waypoint};
use crate::report::figure::Format;
use crate::sensors::{BaroSpec, ImuSpec, MocapSpec, NoiseSpec, SensorSpecs};
use crate::sim::{human_bytes, rows_needed, Feedback, Limits, Method, BYTES_PER_VALUE};
use crate::wind::{Dryden, Gust, WindSpec, W20_LIGHT, W20_MODERATE, W20_SEVERE};

pub(super) struct Validator<'a> {
    pub(super) text: &'a str,
    pub(super) path: &'a Path,
}

impl Validator<'_> {
    /// The line of `key` (dotted: `vehicle.mass`, `mission.segments`) in the file: the first
    /// `name =` line after the table header (or the first line mentioning the last name).
    fn line(&self, key: &str) -> Option<usize> {
        let (table, name) = match key.rsplit_once('.') {
            Some((t, n)) => (Some(t), n),
            None => (None, key),
        };
        let name = name.split('[').next().unwrap_or(name);
        let mut in_table = table.is_none();
        for (i, raw) in self.text.lines().enumerate() {
            let l = raw.trim();
            if let Some(h) = l.strip_prefix('[') {
                let h = h.trim_start_matches('[').trim_end_matches(']').trim();
                if let Some(t) = table {
                    let t0 = t.split('[').next().unwrap_or(t);
                    in_table = h == t0 || h.starts_with(&format!("{t0}."));
                    if h == format!("{t0}.{name}") {
                        return Some(i + 1);
                    }
                }
                continue;
            }
            let is_key = l
                .strip_prefix(name)
                .is_some_and(|rest| rest.trim_start().starts_with('='));
            if in_table && is_key {
                return Some(i + 1);
            }
        }
        None
    }

    fn err(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        ScenarioError {
            file: self.path.to_path_buf(),
            line: self.line(key),
            key: Some(key.to_string()),
            message: message.into(),
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be a positive number, got {}", num(&v))))
        }
    }

    fn finite(&self, key: &str, v: &[f64]) -> Result<(), ScenarioError> {
        match v.iter().find(|x| !x.is_finite()) {
            Some(x) => Err(self.err(key, format!("must be finite, got {}", num(x)))),
            None => Ok(()),
        }
    }

    pub(super) fn scenario(&self, f: File) -> Result<Scenario, ScenarioError> {
        let kind = match f.model.kind.to_ascii_lowercase().as_str() {
            "1d" => ModelKind::Quad1d,
            "2d" => ModelKind::Quad2d,
            "3d" => ModelKind::Quad3d,
            other => {
                return Err(self.err(
                    "model.kind",
                    format!("unknown model '{other}' (use \"1d\", \"2d\" or \"3d\")"),
                ))
            }
        };
        let layout = match f.model.layout.to_ascii_lowercase().as_str() {
            "x" => Layout::X,
            "plus" | "+" => Layout::Plus,
            other => {
                return Err(self.err(
                    "model.layout",
                    format!("unknown layout '{other}' (use \"x\" or \"plus\")"),
                ))
            }
        };
        let g = self.positive("model.g", f.model.g)?;
        for (i, d) in f.model.drag.iter().enumerate() {
            if !(d.is_finite() && *d >= 0.0) {
                return Err(self.err(
                    "model.drag",
                    format!(
                        "component {} must be a non-negative number, got {}",
                        i + 1,
                        num(d)
                    ),
                ));
            }
        }
        if kind != ModelKind::Quad3d && (f.model.motor_dynamics || f.model.drag != [0.0; 3]) {
            return Err(self.err(
                "model.motor_dynamics",
                "motor dynamics and drag exist in the 3D model only",
            ));
        }
        for (on, key) in [
            (f.model.aero, "model.aero"),
            (f.model.ground_effect, "model.ground_effect"),
        ] {
            if on && kind != ModelKind::Quad3d {
                return Err(self.err(
                    key,
                    "aerodynamics and ground effect exist in the 3D model only",
                ));
            }
        }
        let vehicle = self.vehicle(&f.vehicle, g)?;
        let model3d = Model3d {
            layout,
            motor_dynamics: f.model.motor_dynamics,
            drag: f.model.drag,
            aero: f.model.aero,
            ground_effect: f.model.ground_effect,
        };
        let (controller, timing) = self.controller(&f.controller, kind, model3d)?;
        // The Crazyflie firmware's PWM map (Förster 2015) is the Crazyflie 2.0's motors.
        let preset = f.vehicle.preset.as_deref().unwrap_or("crazyflie");
        if controller
            .as_ref()
            .is_some_and(|c| c.key() == "crazyflie_pid")
            && !preset.eq_ignore_ascii_case("crazyflie")
        {
            return Err(self.err(
                "vehicle.preset",
                format!("the crazyflie_pid controller commands the Crazyflie 2.0's motors in PWM units (Förster's PWM-to-thrust map): it flies vehicle.preset = \"crazyflie\" (with any overrides), not '{preset}'"),
            ));
        }
        let plan = self.plan(&f.mission, kind, controller, model3d)?;
        self.bounds(&plan)?;
        let x0 = self.initial(&f.initial, kind, &vehicle, g, f.model.motor_dynamics)?;
        if f.model.ground && f.initial.position[2] < 0.0 {
            return Err(self.err(
                "initial.position",
                format!(
                    "z = {} m is below the ground (model.ground = true)",
                    num(&f.initial.position[2])
                ),
            ));
        }
        let method = self.method(&f.solver)?;
        self.work(&plan, &method, &timing)?;
        let fidelity = self.fidelity(&f, kind, &timing)?;
        let mut formats = Vec::new();
        for s in &f.output.formats {
            match Format::parse(s) {
                Some(fm) if !formats.contains(&fm) => formats.push(fm),
                Some(_) => {}
                None => {
                    return Err(self.err(
                        "output.formats",
                        format!("unknown figure format '{s}' (use \"png\", \"svg\")"),
                    ))
                }
            }
        }
        let name = f.name.unwrap_or_else(|| {
            self.path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into())
        });
        if name.is_empty()
            || name.len() > MAX_NAME
            || name.starts_with('.')
            || name.contains(['/', '\\'])
            || name.chars().any(char::is_control)
        {
            return Err(self.err(
                "name",
                format!("must be a name of 1 to {MAX_NAME} bytes, without path separators, control characters or a leading '.' (it names the output files)"),
            ));
        }
        Ok(Scenario {
            name,
            vehicle,
            g,
            ground: if f.model.ground {
                Ground::On
            } else {
                Ground::Off
            },
            x0,
            method,
            timing,
            plan,
            formats,
            fidelity,
        })
    }

    /// The seed, the sensors and the estimator's feedback, checked against the model and the
    /// controller's rate (they are sampled at its ticks).
    fn fidelity(
        &self,
        f: &File,
        kind: ModelKind,
        timing: &Timing,
    ) -> Result<Fidelity, ScenarioError> {
        let seed = match f.seed {
            None => 0,
            Some(s) => u64::try_from(s)
                .map_err(|_| self.err("seed", format!("must be a whole number ≥ 0, got {s}")))?,
        };
        let sensors = match &f.sensors {
            None => SensorSpecs::default(),
            Some(t) => self.sensors(t)?,
        };
        let feedback = match f.estimator.as_ref().and_then(|e| e.feedback.as_deref()) {
            None | Some("truth") => Feedback::Truth,
            Some("estimate") => Feedback::Estimate,
            Some(other) => {
                return Err(self.err(
                    "estimator.feedback",
                    format!("unknown feedback '{other}' (use \"truth\" or \"estimate\")"),
                ))
            }
        };
        let estimator = match &f.estimator {
            Some(e) => self.estimator(e, &sensors)?,
            None => None,
        };
        let wind = match &f.wind {
            Some(w) => self.wind(w)?,
            None => WindSpec::default(),
        };
        let fidelity = Fidelity {
            wind,
            sensors,
            estimator,
            feedback,
            seed,
        };
        if fidelity.is_off() {
            return Ok(fidelity);
        }
        let first = if f.wind.is_some() {
            "wind"
        } else if f.sensors.is_some() {
            "sensors"
        } else {
            "estimator"
        };
        if kind != ModelKind::Quad3d {
            return Err(self.err(
                first,
                "sensors, wind and estimators exist for the 3D model only (model.kind = \"3d\")",
            ));
        }
        let Timing::Periodic { rate_hz } = *timing else {
            return Err(self.err(
                first,
                "sensors, wind and estimators are sampled at the controller's ticks: they need a closed-loop controller at a rate (controller.rate_hz)",
            ));
        };
        let rates = [
            ("imu", fidelity.sensors.imu.as_ref().map(|s| s.rate_hz)),
            ("mocap", fidelity.sensors.mocap.as_ref().map(|s| s.rate_hz)),
            ("baro", fidelity.sensors.baro.as_ref().map(|s| s.rate_hz)),
        ];
        for (name, rate) in rates {
            let Some(r) = rate else { continue };
            let k = rate_hz / r;
            if !(k.round() >= 1.0 && (k - k.round()).abs() <= 1e-9 * k) {
                return Err(self.err(
                    &format!("sensors.{name}.rate_hz"),
                    format!(
                        "{} Hz must divide the controller's rate {} Hz (a sensor samples every k-th tick, k a whole number)",
                        num(&r),
                        num(&rate_hz)
                    ),
                ));
            }
        }
        if feedback == Feedback::Estimate && fidelity.estimator.is_none() {
            return Err(self.err(
                "estimator.feedback",
                "feedback = \"estimate\" needs an estimator (estimator.kind)",
            ));
        }
        if fidelity.estimator.is_some() && fidelity.sensors.imu.is_none() {
            return Err(self.err(
                "estimator.kind",
                "an estimator is driven by the IMU: add [sensors.imu]",
            ));
        }
        Ok(fidelity)
    }

    /// The `[estimator]` table: its kind and settings. The EKF is told the sensors' own noise
    /// figures unless the file says otherwise (a consistent filter), the complementary filter's
    /// gains default to its module's.
    fn estimator(
        &self,
        e: &EstimatorT,
        sensors: &SensorSpecs,
    ) -> Result<Option<EstimatorSpec>, ScenarioError> {
        let spec = match e.kind.as_deref().map(str::to_ascii_lowercase).as_deref() {
            None => {
                if e.ekf.is_some() || e.complementary.is_some() {
                    return Err(self.err(
                        "estimator.kind",
                        "say which estimator (\"ekf\" or \"complementary\")",
                    ));
                }
                return Ok(None);
            }
            Some("ekf") => {
                if e.complementary.is_some() {
                    return Err(self.err(
                        "estimator.complementary",
                        "settings of another estimator than estimator.kind = \"ekf\"",
                    ));
                }
                let d = EkfSpec::default();
                let t = e.ekf.as_ref();
                // The file's figure, else the sensor's (what the flight computer is told),
                // else the filter's default; a noise-free sensor (0) leaves the default, since
                // a filter told 0 would trust it without limit.
                let pick = |v: Option<f64>, sensor: Option<f64>, default: f64| {
                    v.or(sensor.filter(|s| *s > 0.0)).unwrap_or(default)
                };
                let imu = sensors.imu.as_ref();
                let mocap = sensors.mocap.as_ref();
                EstimatorSpec::Ekf(EkfSpec {
                    accel_noise: pick(
                        t.and_then(|t| t.accel_noise),
                        imu.map(|i| i.accel.noise_density),
                        d.accel_noise,
                    ),
                    gyro_noise: pick(
                        t.and_then(|t| t.gyro_noise),
                        imu.map(|i| i.gyro.noise_density),
                        d.gyro_noise,
                    ),
                    accel_bias_walk: pick(
                        t.and_then(|t| t.accel_bias_walk),
                        imu.map(|i| i.accel.bias_random_walk),
                        d.accel_bias_walk,
                    ),
                    gyro_bias_walk: pick(
                        t.and_then(|t| t.gyro_bias_walk),
                        imu.map(|i| i.gyro.bias_random_walk),
                        d.gyro_bias_walk,
                    ),
                    mocap_pos: pick(
                        t.and_then(|t| t.mocap_pos),
                        mocap.map(|m| m.position_sigma),
                        d.mocap_pos,
                    ),
                    mocap_att: pick(
                        t.and_then(|t| t.mocap_att_deg.map(f64::to_radians)),
                        mocap.map(|m| m.attitude_sigma),
                        d.mocap_att,
                    ),
                    height: pick(
                        t.and_then(|t| t.height),
                        sensors.baro.as_ref().map(|b| b.sigma),
                        d.height,
                    ),
                    init_pos: t.and_then(|t| t.init_pos).unwrap_or(d.init_pos),
                    init_vel: t.and_then(|t| t.init_vel).unwrap_or(d.init_vel),
                    init_att: t
                        .and_then(|t| t.init_att_deg.map(f64::to_radians))
                        .unwrap_or(d.init_att),
                    init_accel_bias: pick(
                        t.and_then(|t| t.init_accel_bias),
                        imu.map(|i| i.accel.initial_bias_sigma),
                        d.init_accel_bias,
                    ),
                    init_gyro_bias: pick(
                        t.and_then(|t| t.init_gyro_bias),
                        imu.map(|i| i.gyro.initial_bias_sigma),
                        d.init_gyro_bias,
                    ),
                })
            }
            Some("complementary") => {
                if e.ekf.is_some() {
                    return Err(self.err(
                        "estimator.ekf",
                        "settings of another estimator than estimator.kind = \"complementary\"",
                    ));
                }
                let d = ComplementarySpec::default();
                let t = e.complementary.as_ref();
                EstimatorSpec::Complementary(ComplementarySpec {
                    k_p: t.and_then(|t| t.k_p).unwrap_or(d.k_p),
                    k_i: t.and_then(|t| t.k_i).unwrap_or(d.k_i),
                    pos_omega: t.and_then(|t| t.pos_omega).unwrap_or(d.pos_omega),
                    pos_zeta: t.and_then(|t| t.pos_zeta).unwrap_or(d.pos_zeta),
                    height_omega: t.and_then(|t| t.height_omega).unwrap_or(d.height_omega),
                })
            }
            Some(other) => {
                return Err(self.err(
                    "estimator.kind",
                    format!("unknown estimator '{other}' (use \"ekf\" or \"complementary\")"),
                ))
            }
        };
        spec.validate().map_err(|err| {
            let table = spec.name();
            let field = match err.field {
                "mocap_att" => "mocap_att_deg",
                "init_att" => "init_att_deg",
                f => f,
            };
            self.err(&format!("estimator.{table}.{field}"), err.to_string())
        })?;
        Ok(Some(spec))
    }

    /// The `[wind]` table: a constant wind, `[[wind.gust]]`s, `[wind.dryden]` turbulence
    /// (W20 given, or the standard's intensity by name).
    fn wind(&self, w: &WindT) -> Result<WindSpec, ScenarioError> {
        let dryden = match &w.dryden {
            None => None,
            Some(d) => {
                let w20 = match (d.w20, d.intensity.as_deref()) {
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            "wind.dryden.intensity",
                            "give w20 or intensity, not both",
                        ))
                    }
                    (Some(v), None) => v,
                    (None, Some("light")) => W20_LIGHT,
                    (None, Some("moderate")) => W20_MODERATE,
                    (None, Some("severe")) => W20_SEVERE,
                    (None, Some(other)) => {
                        return Err(self.err(
                            "wind.dryden.intensity",
                            format!("unknown intensity '{other}' (use \"light\", \"moderate\" or \"severe\": W20 = 15, 30, 45 kt)"),
                        ))
                    }
                    (None, None) if d.sigma.is_some() => 0.0,
                    (None, None) => {
                        return Err(self.err(
                            "wind.dryden",
                            "give the turbulence's strength: w20 [m/s], intensity or sigma",
                        ))
                    }
                };
                Some(Dryden {
                    altitude: d.altitude,
                    w20,
                    sigma: d.sigma,
                    airspeed: d.airspeed,
                })
            }
        };
        let spec = WindSpec {
            constant: w.constant.unwrap_or([0.0; 3]),
            gusts: w
                .gust
                .iter()
                .map(|g| Gust {
                    start: g.start,
                    duration: g.duration,
                    amplitude: g.amplitude,
                })
                .collect(),
            dryden,
        };
        spec.validate().map_err(|e| {
            let key = format!("wind.{}", e.field.replacen("gusts", "gust", 1));
            self.err(
                &key,
                format!("must be {}, got {}", e.requirement, num(&e.value)),
            )
        })?;
        Ok(spec)
    }

    /// The `[sensors]` tables: each sensor's defaults (`sensors` module) with the file's
    /// overrides, checked.
    fn sensors(&self, t: &SensorsT) -> Result<SensorSpecs, ScenarioError> {
        fn noise(t: &Option<NoiseT>, d: NoiseSpec) -> NoiseSpec {
            let Some(t) = t else { return d };
            NoiseSpec {
                noise_density: t.noise_density.unwrap_or(d.noise_density),
                bias_random_walk: t.bias_random_walk.unwrap_or(d.bias_random_walk),
                initial_bias: t.initial_bias.unwrap_or(d.initial_bias),
                initial_bias_sigma: t.initial_bias_sigma.unwrap_or(d.initial_bias_sigma),
            }
        }
        let imu = t.imu.as_ref().map(|i| {
            let d = ImuSpec::default();
            ImuSpec {
                rate_hz: i.rate_hz.unwrap_or(d.rate_hz),
                accel: noise(&i.accel, d.accel),
                gyro: noise(&i.gyro, d.gyro),
            }
        });
        let mocap = t.mocap.as_ref().map(|m| {
            let d = MocapSpec::default();
            MocapSpec {
                rate_hz: m.rate_hz.unwrap_or(d.rate_hz),
                position_sigma: m.position_sigma.unwrap_or(d.position_sigma),
                attitude_sigma: m
                    .attitude_sigma_deg
                    .map_or(d.attitude_sigma, f64::to_radians),
                latency: m.latency.unwrap_or(d.latency),
                dropout: m.dropout.unwrap_or(d.dropout),
            }
        });
        let baro = t.baro.as_ref().map(|b| {
            let d = BaroSpec::default();
            BaroSpec {
                rate_hz: b.rate_hz.unwrap_or(d.rate_hz),
                sigma: b.sigma.unwrap_or(d.sigma),
                bias_random_walk: b.bias_random_walk.unwrap_or(d.bias_random_walk),
            }
        });
        let specs = SensorSpecs { imu, mocap, baro };
        specs.validate().map_err(|e| {
            let field = if e.field == "attitude_sigma" {
                "attitude_sigma_deg"
            } else {
                e.field
            };
            let value = if e.field == "attitude_sigma" {
                e.value.to_degrees()
            } else {
                e.value
            };
            self.err(
                &format!("sensors.{}.{field}", e.sensor),
                format!("must be {}, got {}", e.requirement, num(&value)),
            )
        })?;
        Ok(specs)
    }

    fn vehicle(&self, v: &VehicleT, g: f64) -> Result<Vehicle, ScenarioError> {
        let preset = v.preset.as_deref().unwrap_or("crazyflie");
        let mut out =
            Vehicle::preset(preset).map_err(|e| self.err("vehicle.preset", e.to_string()))?;
        let mut any = false;
        macro_rules! set {
            ($($field:ident),*) => {$(
                if let Some(x) = v.$field {
                    out.$field = x;
                    any = true;
                }
            )*};
        }
        set!(
            mass,
            ixx,
            iyy,
            izz,
            arm,
            k_f,
            k_m,
            motor_time_constant,
            omega_min,
            omega_max,
            c_d,
            k_d,
            k_z,
            k_h,
            k_flap,
            rotor_radius
        );
        if any {
            out.name = format!("{preset} (modified)");
        }
        out.validate()
            .map_err(|e| self.err(&format!("vehicle.{}", e.field), e.to_string()))?;
        if !out.can_hover(g) {
            let need = out.hover_speed(g);
            return Err(self.err(
                "vehicle.omega_max",
                format!(
                    "the motors cannot carry the vehicle: hover needs {need:.1} rad/s per motor, the limit is {} rad/s",
                    out.omega_max
                ),
            ));
        }
        Ok(out)
    }

    /// The closed-loop controller the file names (`None`: open loop) and when it runs. One
    /// arm per controller of `controllers.rs`.
    fn controller(
        &self,
        c: &ControllerT,
        kind: ModelKind,
        model3d: Model3d,
    ) -> Result<(Option<Arc<dyn FlightController>>, Timing), ScenarioError> {
        let name = c.kind.as_deref().unwrap_or("none").to_ascii_lowercase();
        let fits = |ok: bool, model: &str| {
            if ok {
                Ok(())
            } else {
                Err(self.err(
                    "controller.kind",
                    format!("the {name} controller flies the {model} model"),
                ))
            }
        };
        let unused = [
            ("altitude", c.altitude.is_some()),
            ("planar", c.planar.is_some()),
            ("geometric", c.geometric.is_some()),
            ("crazyflie_pid", c.crazyflie_pid.is_some()),
        ];
        for (table, present) in unused {
            if present && table != name {
                return Err(self.err(
                    &format!("controller.{table}"),
                    format!("gains given for '{table}' but controller.kind is '{name}'"),
                ));
            }
        }
        let choice: Option<Arc<dyn FlightController>> = match name.as_str() {
            "none" => None,
            "altitude" => {
                fits(kind == ModelKind::Quad1d, "1D")?;
                let d = AltitudeGains::default();
                let t = c.altitude.as_ref();
                let get = |v: Option<f64>, dflt: f64, key: &str| -> Result<f64, ScenarioError> {
                    let x = v.unwrap_or(dflt);
                    if x.is_finite() && x >= 0.0 {
                        Ok(x)
                    } else {
                        Err(self.err(key, format!("must be a non-negative number, got {}", num(&x))))
                    }
                };
                Some(Arc::new(AltitudeSpec {
                    gains: AltitudeGains {
                        kp: get(t.and_then(|t| t.kp), d.kp, "controller.altitude.kp")?,
                        ki: get(t.and_then(|t| t.ki), d.ki, "controller.altitude.ki")?,
                        kd: get(t.and_then(|t| t.kd), d.kd, "controller.altitude.kd")?,
                    },
                    anti_windup: t.and_then(|t| t.anti_windup).unwrap_or(true),
                }))
            }
            "planar" => {
                fits(kind == ModelKind::Quad2d, "2D")?;
                let d = PlanarGains::default();
                let t = c.planar.as_ref();
                let get = |v: Option<f64>, dflt: f64, key: &str| self.positive(key, v.unwrap_or(dflt));
                Some(Arc::new(PlanarSpec { gains: PlanarGains {
                    kp_y: get(t.and_then(|t| t.kp_y), d.kp_y, "controller.planar.kp_y")?,
                    kd_y: get(t.and_then(|t| t.kd_y), d.kd_y, "controller.planar.kd_y")?,
                    kp_z: get(t.and_then(|t| t.kp_z), d.kp_z, "controller.planar.kp_z")?,
                    kd_z: get(t.and_then(|t| t.kd_z), d.kd_z, "controller.planar.kd_z")?,
                    kp_roll: get(t.and_then(|t| t.kp_roll), d.kp_roll, "controller.planar.kp_roll")?,
                    kd_roll: get(t.and_then(|t| t.kd_roll), d.kd_roll, "controller.planar.kd_roll")?,
                    max_roll: get(t.and_then(|t| t.max_roll_deg), d.max_roll.to_degrees(), "controller.planar.max_roll_deg")?
                        .to_radians(),
                }}))
            }
            "geometric" => {
                fits(kind == ModelKind::Quad3d, "3D")?;
                let d = GeometricGains::default();
                let t = c.geometric.as_ref();
                let kp_pos = t.and_then(|t| t.kp_pos).unwrap_or(d.kp_pos);
                let kd_pos = t.and_then(|t| t.kd_pos).unwrap_or(d.kd_pos);
                for (key, v) in [("controller.geometric.kp_pos", kp_pos), ("controller.geometric.kd_pos", kd_pos)] {
                    for x in v {
                        self.positive(key, x)?;
                    }
                }
                Some(Arc::new(GeometricSpec { model: model3d, gains: GeometricGains {
                    kp_pos,
                    kd_pos,
                    kp_att: self.positive("controller.geometric.kp_att", t.and_then(|t| t.kp_att).unwrap_or(d.kp_att))?,
                    kd_att: self.positive("controller.geometric.kd_att", t.and_then(|t| t.kd_att).unwrap_or(d.kd_att))?,
                }}))
            }
            "crazyflie_pid" => {
                fits(kind == ModelKind::Quad3d, "3D")?;
                if model3d.layout != Layout::X {
                    return Err(self.err(
                        "model.layout",
                        "the Crazyflie firmware's power distribution is for the X layout (model.layout = \"x\")",
                    ));
                }
                let rate = CascadeRate::new(c.rate_hz.unwrap_or(ATTITUDE_RATE))
                    .map_err(|e| self.err("controller.rate_hz", e.to_string()))?;
                let d = CrazyfliePidGains::default();
                let t = c.crazyflie_pid.as_ref();
                let key = |k: &str| format!("controller.crazyflie_pid.{k}");
                let gains3 = |v: Option<[f64; 3]>, dflt: [f64; 3], k: &str| -> Result<[f64; 3], ScenarioError> {
                    let a = v.unwrap_or(dflt);
                    match a.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
                        Some(x) => Err(self.err(&key(k), format!("must be non-negative numbers, got {}", num(x)))),
                        None => Ok(a),
                    }
                };
                let pwm = |v: Option<f64>, dflt: f64, k: &str| -> Result<f64, ScenarioError> {
                    let x = v.unwrap_or(dflt);
                    if x.is_finite() && (0.0..=PWM_MAX).contains(&x) {
                        Ok(x)
                    } else {
                        Err(self.err(&key(k), format!("must be a PWM value in 0..65535, got {}", num(&x))))
                    }
                };
                let rp = t.and_then(|t| t.rp_limit_deg).unwrap_or(d.rp_limit);
                if let Some(x) = rp.iter().find(|x| !(x.is_finite() && **x > 0.0 && **x < 90.0)) {
                    return Err(self.err(&key("rp_limit_deg"), format!("must be angles in (0, 90) degrees, got {}", num(x))));
                }
                let vel_max = t.and_then(|t| t.vel_max).unwrap_or(d.vel_max);
                for x in vel_max {
                    self.positive(&key("vel_max"), x)?;
                }
                Some(Arc::new(CrazyfliePidSpec { model: model3d, rate, gains: CrazyfliePidGains {
                    pos_kp: gains3(t.and_then(|t| t.pos_kp), d.pos_kp, "pos_kp")?,
                    pos_ki: gains3(t.and_then(|t| t.pos_ki), d.pos_ki, "pos_ki")?,
                    pos_kd: gains3(t.and_then(|t| t.pos_kd), d.pos_kd, "pos_kd")?,
                    vel_kp: gains3(t.and_then(|t| t.vel_kp), d.vel_kp, "vel_kp")?,
                    vel_ki: gains3(t.and_then(|t| t.vel_ki), d.vel_ki, "vel_ki")?,
                    vel_kd: gains3(t.and_then(|t| t.vel_kd), d.vel_kd, "vel_kd")?,
                    att_kp: gains3(t.and_then(|t| t.att_kp), d.att_kp, "att_kp")?,
                    att_ki: gains3(t.and_then(|t| t.att_ki), d.att_ki, "att_ki")?,
                    att_kd: gains3(t.and_then(|t| t.att_kd), d.att_kd, "att_kd")?,
                    rate_kp: gains3(t.and_then(|t| t.rate_kp), d.rate_kp, "rate_kp")?,
                    rate_ki: gains3(t.and_then(|t| t.rate_ki), d.rate_ki, "rate_ki")?,
                    rate_kd: gains3(t.and_then(|t| t.rate_kd), d.rate_kd, "rate_kd")?,
                    thrust_base: pwm(t.and_then(|t| t.thrust_base), d.thrust_base, "thrust_base")?,
                    thrust_min: pwm(t.and_then(|t| t.thrust_min), d.thrust_min, "thrust_min")?,
                    rp_limit: rp,
                    vel_max,
                    ..d
                }}))
            }
            other => {
                return Err(self.err(
                    "controller.kind",
                    format!("unknown controller '{other}' (use \"none\", \"altitude\", \"planar\", \"geometric\" or \"crazyflie_pid\")"),
                ))
            }
        };
        let timing = match c.rate_hz {
            // The Crazyflie firmware's PID is discrete: by default at its ATTITUDE_RATE.
            None if name == "crazyflie_pid" => Timing::Periodic {
                rate_hz: ATTITUDE_RATE,
            },
            None => Timing::Continuous,
            Some(r) => Timing::Periodic {
                rate_hz: self.positive("controller.rate_hz", r)?,
            },
        };
        if choice.is_none() && c.rate_hz.is_some() {
            return Err(self.err(
                "controller.rate_hz",
                "an open-loop scenario has no controller to run at a rate",
            ));
        }
        Ok((choice, timing))
    }

    /// The mission, paired with the controller: open-loop segments for no controller, a
    /// reference for the others (waypoints for the 1D and 2D models).
    fn plan(
        &self,
        m: &MissionT,
        kind: ModelKind,
        c: Option<Arc<dyn FlightController>>,
        model3d: Model3d,
    ) -> Result<Plan, ScenarioError> {
        let Some(controller) = c else {
            let refs = [
                ("mission.waypoints", m.waypoints.is_some()),
                ("mission.circle", m.circle.is_some()),
                ("mission.figure_eight", m.figure_eight.is_some()),
            ];
            if let Some((key, _)) = refs.iter().find(|r| r.1) {
                return Err(self.err(
                    key,
                    "needs a controller (controller.kind); open-loop flights use mission.segments",
                ));
            }
            let model = match kind {
                ModelKind::Quad1d => ModelChoice::Quad1d,
                ModelKind::Quad2d => ModelChoice::Quad2d,
                ModelKind::Quad3d => ModelChoice::Quad3d(model3d),
            };
            let (schedule, ratios) = self.segments(m)?;
            return Ok(Plan::OpenLoop {
                model,
                schedule,
                ratios,
            });
        };
        let reference = match controller.model() {
            ModelChoice::Quad3d(_) => self.reference(m)?,
            ModelChoice::Quad1d | ModelChoice::Quad2d => Reference::Waypoints(self.waypoints(m)?),
        };
        Ok(Plan::ClosedLoop {
            controller,
            reference,
        })
    }

    /// An open-loop mission: its segments and thrust ratios.
    fn segments(&self, m: &MissionT) -> Result<(Schedule, ThrustRatios), ScenarioError> {
        let Some(segs) = &m.segments else {
            return Err(self.err("mission", "an open-loop scenario needs mission.segments"));
        };
        if segs.is_empty() {
            return Err(self.err("mission.segments", "needs at least one segment"));
        }
        let d = ThrustRatios::default();
        let r = m.ratios.as_ref();
        let ratios = ThrustRatios {
            ascend: r.and_then(|r| r.ascend).unwrap_or(d.ascend),
            hover: r.and_then(|r| r.hover).unwrap_or(d.hover),
            descend: r.and_then(|r| r.descend).unwrap_or(d.descend),
        };
        ratios
            .validate()
            .map_err(|e| self.err("mission.ratios", e.to_string()))?;
        let mut segments = Vec::new();
        for (i, s) in segs.iter().enumerate() {
            let key = "mission.segments";
            let mode = match (s.mode.to_ascii_lowercase().as_str(), s.thrust, s.motor_speeds) {
                ("ascend", None, None) => FlightMode::Ascend,
                ("hover", None, None) => FlightMode::Hover,
                ("descend", None, None) => FlightMode::Descend,
                ("thrust", Some(t), None) => FlightMode::Thrust(t),
                ("speeds", None, Some(w)) => FlightMode::Speeds(w),
                (mode, _, _) => {
                    return Err(self.err(
                        key,
                        format!(
                            "segment {}: mode {mode:?} with these keys is not a mode (ascend, hover, descend; thrust = N with mode \"thrust\"; motor_speeds = [4 × rad/s] with mode \"speeds\")",
                            i + 1
                        ),
                    ))
                }
            };
            segments.push(Segment {
                mode,
                duration: s.duration,
            });
        }
        let schedule = Schedule { segments };
        schedule
            .validate()
            .map_err(|e| self.err("mission.segments", e.to_string()))?;
        Ok((schedule, ratios))
    }

    /// What no mission may be: longer than [`MAX_DURATION`], with a segment too short to tell
    /// its end from its start, or reaching farther than [`MAX_DISTANCE`] from the origin.
    fn bounds(&self, plan: &Plan) -> Result<(), ScenarioError> {
        let key = match plan {
            Plan::OpenLoop { .. } => "mission.segments",
            Plan::ClosedLoop { reference, .. } => match reference {
                Reference::Circle { .. } => "mission.circle",
                Reference::FigureEight { .. } => "mission.figure_eight",
                _ => "mission.waypoints",
            },
        };
        let d = plan.duration();
        if d > MAX_DURATION {
            return Err(self.err(
                key,
                format!(
                    "the mission lasts {} s; the most is {MAX_DURATION:e} s",
                    num(&d)
                ),
            ));
        }
        let b = plan.reference().boundaries();
        if let Some(i) = b.windows(2).position(|w| w[1] <= w[0]) {
            return Err(self.err(
                key,
                format!(
                    "segment {}: {} s after {} s is the same time in double precision; make it longer or the ones before shorter",
                    i + 1,
                    num(&(plan.reference().duration_of(i))),
                    num(&b[i])
                ),
            ));
        }
        let far = |p: &[f64; 3], reach: f64| p.iter().any(|v| v.abs() + reach > MAX_DISTANCE);
        let beyond = match plan.reference() {
            Reference::Waypoints(w) => w.iter().any(|w| far(&w.pos, 0.0)),
            Reference::Circle { center, radius, .. } => far(&center, radius),
            Reference::FigureEight { center, a, b, .. } => far(&center, a.max(b)),
            Reference::Open { .. } => false,
        };
        if beyond {
            return Err(self.err(
                key,
                format!("the reference reaches farther than {MAX_DISTANCE:e} m from the origin"),
            ));
        }
        Ok(())
    }

    /// What no closed-loop mission has: open-loop segments.
    fn no_segments(&self, m: &MissionT) -> Result<(), ScenarioError> {
        if m.segments.is_some() || m.ratios.is_some() {
            return Err(self.err("mission.segments", "a closed-loop scenario follows mission.waypoints, circle or figure_eight, not segments"));
        }
        Ok(())
    }

    fn exactly_one(&self) -> ScenarioError {
        self.err(
            "mission",
            "give exactly one of mission.waypoints, mission.circle, mission.figure_eight",
        )
    }

    fn waypoint_list(w: &[super::file::WaypointT]) -> Vec<Waypoint> {
        w.iter()
            .map(|w| Waypoint {
                pos: w.position,
                yaw: w.yaw_deg.to_radians(),
                hold: w.hold,
            })
            .collect()
    }

    /// The waypoints of a closed-loop mission for the 1D and 2D controllers.
    fn waypoints(&self, m: &MissionT) -> Result<Vec<Waypoint>, ScenarioError> {
        self.no_segments(m)?;
        let w = match (&m.waypoints, &m.circle, &m.figure_eight) {
            (Some(w), None, None) => Self::waypoint_list(w),
            (None, Some(_), None) | (None, None, Some(_)) => {
                return Err(self.err(
                    "mission",
                    "circle and figure_eight references are for the 3D model",
                ))
            }
            _ => return Err(self.exactly_one()),
        };
        Reference::Waypoints(w.clone())
            .validate()
            .map_err(|e| self.err("mission", e.to_string()))?;
        Ok(w)
    }

    /// The reference of a closed-loop 3D mission: waypoints, a circle or a figure-eight.
    fn reference(&self, m: &MissionT) -> Result<Reference, ScenarioError> {
        self.no_segments(m)?;
        let reference = match (&m.waypoints, &m.circle, &m.figure_eight) {
            (Some(w), None, None) => Reference::Waypoints(Self::waypoint_list(w)),
            (None, Some(c), None) => {
                self.finite("mission.circle.center", &c.center)?;
                Reference::Circle {
                    center: c.center,
                    radius: self.positive("mission.circle.radius", c.radius)?,
                    period: c.period,
                    duration: c.duration,
                }
            }
            (None, None, Some(e)) => {
                self.finite("mission.figure_eight.center", &e.center)?;
                Reference::FigureEight {
                    center: e.center,
                    a: self.positive("mission.figure_eight.a", e.a)?,
                    b: self.positive("mission.figure_eight.b", e.b)?,
                    period: e.period,
                    duration: e.duration,
                }
            }
            _ => return Err(self.exactly_one()),
        };
        reference
            .validate()
            .map_err(|e| self.err("mission", e.to_string()))?;
        Ok(reference)
    }

    fn initial(
        &self,
        i: &InitialT,
        kind: ModelKind,
        v: &Vehicle,
        g: f64,
        motors: bool,
    ) -> Result<Vec<f64>, ScenarioError> {
        for (key, a) in [
            ("initial.position", &i.position[..]),
            ("initial.velocity", &i.velocity[..]),
            ("initial.attitude_deg", &i.attitude_deg[..]),
            ("initial.body_rates", &i.body_rates[..]),
        ] {
            self.finite(key, a)?;
        }
        let [p, vel, att, w] = [i.position, i.velocity, i.attitude_deg, i.body_rates];
        Ok(match kind {
            ModelKind::Quad1d => vec![p[2], vel[2]],
            ModelKind::Quad2d => vec![p[1], p[2], att[0].to_radians(), vel[1], vel[2], w[0]],
            ModelKind::Quad3d => {
                let q = nalgebra::UnitQuaternion::from_euler_angles(
                    att[0].to_radians(),
                    att[1].to_radians(),
                    att[2].to_radians(),
                );
                let mut x = vec![
                    p[0], p[1], p[2], vel[0], vel[1], vel[2], q.w, q.i, q.j, q.k, w[0], w[1], w[2],
                ];
                debug_assert_eq!(x.len(), QUAT.end + 3);
                if motors {
                    let wm = i.motor_speed.unwrap_or_else(|| v.hover_speed(g));
                    if !(wm.is_finite() && wm >= 0.0) {
                        return Err(self.err(
                            "initial.motor_speed",
                            format!("must be a non-negative number of rad/s, got {}", num(&wm)),
                        ));
                    }
                    x.extend_from_slice(&[wm; MOTORS.end - MOTORS.start]);
                } else if i.motor_speed.is_some() {
                    return Err(self.err(
                        "initial.motor_speed",
                        "motor speeds are states only with model.motor_dynamics = true",
                    ));
                }
                x
            }
        })
    }

    /// Refuses runs whose step or tick count alone would take too long (a typo like
    /// `dt = 1e-12`) or whose stored rows would pass the memory budget (`sim::Limits`), before
    /// anything is allocated: what `run` refuses up front, `check` refuses.
    fn work(&self, plan: &Plan, method: &Method, timing: &Timing) -> Result<(), ScenarioError> {
        let duration = plan.duration();
        let check = |key: &str, count: f64, what: &str| {
            if count > MAX_STEPS {
                Err(self.err(
                    key,
                    format!("{duration} s needs {count:.3e} {what}; the limit is {MAX_STEPS:e}"),
                ))
            } else {
                Ok(())
            }
        };
        match method {
            Method::Euler { dt } | Method::Rk4 { dt } => {
                check("solver.dt", duration / dt, "steps")?
            }
            Method::Ode45(o) => {
                if let Some(h) = o.max_step {
                    check("solver.max_step", duration / h, "steps at least")?;
                }
            }
        }
        if let Timing::Periodic { rate_hz } = timing {
            check("controller.rate_hz", duration * rate_hz, "controller ticks")?;
        }
        let limits = Limits::default();
        let values = plan.row_values();
        let max_rows = limits.max_rows(values);
        let budget = human_bytes(limits.memory);
        if let Method::Ode45(o) = method {
            if o.refine > max_rows {
                return Err(self.err(
                    "solver.refine",
                    format!("{} output rows per step pass the {max_rows} rows that fit the memory budget of {budget}", o.refine),
                ));
            }
        }
        let key = match (timing, method) {
            (Timing::Continuous, Method::Ode45(_)) => return Ok(()),
            (Timing::Periodic { .. }, _) => "controller.rate_hz",
            (Timing::Continuous, _) => "solver.dt",
        };
        match rows_needed(&plan.reference().boundaries(), timing, method) {
            Some(r) if r <= max_rows => Ok(()),
            r => {
                let rows = r.map_or("too many".to_string(), |r| format!("{r:.3e}"));
                let bytes = r.map_or("too much".to_string(), |r| {
                    human_bytes((r as u64).saturating_mul(values as u64 * BYTES_PER_VALUE))
                });
                Err(self.err(
                    key,
                    format!("{duration} s stores {rows} rows of {values} values, {bytes} with its outputs; the memory budget is {budget} ({max_rows} rows)"),
                ))
            }
        }
    }

    fn method(&self, s: &SolverT) -> Result<Method, ScenarioError> {
        match s.method.to_ascii_lowercase().as_str() {
            "euler" => Ok(Method::Euler {
                dt: self.positive("solver.dt", s.dt)?,
            }),
            "rk4" => Ok(Method::Rk4 {
                dt: self.positive("solver.dt", s.dt)?,
            }),
            "ode45" => {
                let rtol = self.positive("solver.rel_tol", s.rel_tol)?;
                if !(s.abs_tol.is_finite() && s.abs_tol >= 0.0) {
                    return Err(self.err(
                        "solver.abs_tol",
                        format!("must be a non-negative number, got {}", num(&s.abs_tol)),
                    ));
                }
                if s.refine < 1 {
                    return Err(self.err("solver.refine", "must be at least 1"));
                }
                let max_step = s
                    .max_step
                    .map(|m| self.positive("solver.max_step", m))
                    .transpose()?;
                let initial_step = s
                    .initial_step
                    .map(|m| self.positive("solver.initial_step", m))
                    .transpose()?;
                Ok(Method::Ode45(Ode45Options {
                    rel_tol: rtol,
                    abs_tol: AbsTol::Scalar(s.abs_tol),
                    max_step,
                    initial_step,
                    refine: s.refine,
                    // A stiff or singular problem stops with a clear error instead of running on.
                    max_steps: Some(MAX_STEPS as usize),
                    ..Default::default()
                }))
            }
            other => Err(self.err(
                "solver.method",
                format!("unknown method '{other}' (use \"euler\", \"rk4\" or \"ode45\")"),
            )),
        }
    }
}
