//! `quadsim._quadsim.VectorKernel`: the vector environment's physics ([`quadsim::sim::vector`])
//! for `quadsim.gym`, on NumPy buffers the Python side owns.
//!
//! `step` reads the states and actions where NumPy keeps them (no copy), releases the GIL and
//! steps contiguous chunks of envs on rayon's threads, each chunk in SIMD lanes.

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1, PyReadwriteArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quadsim::control::inner::ActionLevel;
use quadsim::model::{Ground, Vehicle};
use quadsim::sim::vector::{VectorEnvs, VectorSpec};
use rayon::prelude::*;

/// Envs per chunk below which a step stays on the calling thread (a thread's wake-up costs more
/// than stepping this many).
const SERIAL_BELOW: usize = 64;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// N 3D quadrotors under an inner loop, stepped one action period at a time.
#[pyclass(module = "quadsim._quadsim")]
pub struct VectorKernel {
    envs: VectorEnvs,
    nominal: Vehicle,
    threads: usize,
    /// Physical actions of `step_observe` (num_envs × 4), allocated once.
    scratch: Vec<f64>,
}

#[pymethods]
impl VectorKernel {
    /// `n` envs of the vehicle preset `vehicle` with actions at `level` ("motor_speeds",
    /// "thrust_rates", "thrust_attitude"), RK4 at `physics_hz`, actions at `action_hz`; `threads`
    /// (default: all cores) steps chunks of envs in parallel.
    #[new]
    #[pyo3(signature = (n, *, vehicle="crazyflie", level="thrust_rates", physics_hz=500.0, action_hz=100.0, motor_lag=true, ground=true, g=9.81, threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        n: usize,
        vehicle: &str,
        level: &str,
        physics_hz: f64,
        action_hz: f64,
        motor_lag: bool,
        ground: bool,
        g: f64,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let nominal = Vehicle::preset(vehicle).map_err(value_error)?;
        let level = ActionLevel::from_key(level).ok_or_else(|| {
            PyValueError::new_err(format!(
                "action level must be 'motor_speeds', 'thrust_rates' or 'thrust_attitude', got {level:?}"
            ))
        })?;
        let spec = VectorSpec {
            vehicle: nominal.clone(),
            g,
            level,
            physics_hz,
            action_hz,
            motor_lag,
            ground: if ground { Ground::On } else { Ground::Off },
            ..VectorSpec::default()
        };
        let envs = VectorEnvs::new(spec, n).map_err(value_error)?;
        let threads = match threads {
            Some(0) => return Err(PyValueError::new_err("threads must be at least 1")),
            Some(t) => t,
            None => rayon::current_num_threads(),
        };
        let scratch = vec![0.0; 4 * envs.len()];
        Ok(VectorKernel {
            envs,
            nominal,
            threads,
            scratch,
        })
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }
    /// State components per env (17 with motor lag, 13 without).
    #[getter]
    fn dim(&self) -> usize {
        self.envs.dim()
    }
    /// Physics steps per action.
    #[getter]
    fn substeps(&self) -> usize {
        self.envs.substeps()
    }
    /// Seconds per action.
    #[getter]
    fn period(&self) -> f64 {
        self.envs.period()
    }
    /// The action level's key.
    #[getter]
    fn level(&self) -> &'static str {
        self.envs.spec().level.key()
    }
    /// Threads a step uses.
    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }

    /// The nominal vehicle's parameters (units in the keys).
    fn nominal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let v = &self.nominal;
        let d = PyDict::new(py);
        d.set_item("name", &v.name)?;
        d.set_item("mass_kg", v.mass)?;
        d.set_item("Ixx_kg_m2", v.ixx)?;
        d.set_item("Iyy_kg_m2", v.iyy)?;
        d.set_item("Izz_kg_m2", v.izz)?;
        d.set_item("kF_N_per_rad2_s2", v.k_f)?;
        d.set_item("motor_time_constant_s", v.motor_time_constant)?;
        d.set_item("omega_min_rad_s", v.omega_min)?;
        d.set_item("omega_max_rad_s", v.omega_max)?;
        d.set_item("hover_speed_rad_s", v.hover_speed(self.envs.spec().g))?;
        Ok(d)
    }

    /// A state at rest at `position` [m], level, motors at the hover speed.
    fn rest_state<'py>(&self, py: Python<'py>, position: [f64; 3]) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.envs.rest_state(position))
    }

    /// The action that hovers the nominal vehicle, in physical units.
    fn hover_action(&self) -> [f64; 4] {
        self.envs.hover_action()
    }

    /// New start states for the envs `index`, in place in `states`: env `index[j]` starts at
    /// `start[j]` [m] plus `draws[j]`, whose 12 columns are the offsets of position [m],
    /// velocity [m/s], attitude (roll, pitch, yaw in degrees, Z-Y-X) and body rates [rad/s],
    /// with the motors (when they are states) at the nominal hover speed and z kept ≥ 0.
    fn reset_rows(
        &self,
        mut states: PyReadwriteArray2<'_, f64>,
        index: PyReadonlyArray1<'_, i64>,
        start: PyReadonlyArray2<'_, f64>,
        draws: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<()> {
        let n = self.envs.len();
        let dim = self.envs.dim();
        let x = states
            .as_slice_mut()
            .map_err(|_| PyValueError::new_err("states must be a C-contiguous float64 array"))?;
        let index = index.as_array();
        let k = index.len();
        let st = start
            .as_slice()
            .map_err(|_| PyValueError::new_err("start must be a C-contiguous float64 array"))?;
        let d = draws
            .as_slice()
            .map_err(|_| PyValueError::new_err("draws must be a C-contiguous float64 array"))?;
        if x.len() != n * dim || st.len() != k * 3 || d.len() != k * 12 {
            return Err(PyValueError::new_err(format!(
                "reset_rows: states must be {n} × {dim}, start {k} × 3 and draws {k} × 12"
            )));
        }
        let rest = self.envs.rest_state([0.0; 3]);
        for (j, &i) in index.iter().enumerate() {
            let i = usize::try_from(i).ok().filter(|&i| i < n).ok_or_else(|| {
                PyValueError::new_err(format!("reset_rows: env {i} does not exist"))
            })?;
            let row = &mut x[i * dim..(i + 1) * dim];
            let dj = &d[j * 12..(j + 1) * 12];
            row.copy_from_slice(&rest);
            for c in 0..3 {
                row[c] = st[j * 3 + c] + dj[c];
                row[3 + c] = dj[3 + c];
                row[10 + c] = dj[9 + c];
            }
            row[2] = row[2].max(0.0);
            // q = qz(yaw)·qy(pitch)·qx(roll).
            let half = |deg: f64| (deg.to_radians() / 2.0).sin_cos();
            let ((sr, cr), (sp, cp), (sy, cy)) = (half(dj[6]), half(dj[7]), half(dj[8]));
            row[6] = cy * cp * cr + sy * sp * sr;
            row[7] = cy * cp * sr - sy * sp * cr;
            row[8] = cy * sp * cr + sy * cp * sr;
            row[9] = sy * cp * cr - cy * sp * sr;
        }
        Ok(())
    }

    /// Sets the plants of envs `index` (domain randomisation): the nominal vehicle with these
    /// masses [kg], inertias [kg·m²], kF [N/(rad/s)²] and motor time constants [s].
    #[allow(clippy::too_many_arguments)]
    fn set_plants(
        &mut self,
        index: PyReadonlyArray1<'_, i64>,
        mass: PyReadonlyArray1<'_, f64>,
        ixx: PyReadonlyArray1<'_, f64>,
        iyy: PyReadonlyArray1<'_, f64>,
        izz: PyReadonlyArray1<'_, f64>,
        k_f: PyReadonlyArray1<'_, f64>,
        motor_time_constant: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<()> {
        let index = index.as_array();
        let cols = [
            mass.as_array(),
            ixx.as_array(),
            iyy.as_array(),
            izz.as_array(),
            k_f.as_array(),
            motor_time_constant.as_array(),
        ];
        if cols.iter().any(|c| c.len() != index.len()) {
            return Err(PyValueError::new_err(
                "set_plants: every parameter array needs one value per index",
            ));
        }
        for (k, &i) in index.iter().enumerate() {
            let i = usize::try_from(i).map_err(|_| {
                PyValueError::new_err(format!("set_plants: env index {i} is negative"))
            })?;
            let mut v = self.nominal.clone();
            v.mass = cols[0][k];
            v.ixx = cols[1][k];
            v.iyy = cols[2][k];
            v.izz = cols[3][k];
            v.k_f = cols[4][k];
            v.motor_time_constant = cols[5][k];
            self.envs
                .set_plant(i, &v)
                .map_err(|e| PyValueError::new_err(format!("env {i}: {e}")))?;
        }
        Ok(())
    }

    /// Advances every env by one action period, in place: `states` (num_envs × dim, float64,
    /// C order, writeable), `actions` (num_envs × 4, float64, physical units), `ok` (num_envs,
    /// bool) set false where an env's state turned non-finite or its action was not finite.
    /// The GIL is released meanwhile.
    fn step(
        &self,
        py: Python<'_>,
        mut states: PyReadwriteArray2<'_, f64>,
        actions: PyReadonlyArray2<'_, f64>,
        mut ok: PyReadwriteArray1<'_, bool>,
    ) -> PyResult<()> {
        let n = self.envs.len();
        let dim = self.envs.dim();
        let s = states
            .as_slice_mut()
            .map_err(|_| PyValueError::new_err("states must be a C-contiguous float64 array"))?;
        let a = actions
            .as_slice()
            .map_err(|_| PyValueError::new_err("actions must be a C-contiguous float64 array"))?;
        let o = ok
            .as_slice_mut()
            .map_err(|_| PyValueError::new_err("ok must be a contiguous bool array"))?;
        if s.len() != n * dim || a.len() != n * 4 || o.len() != n {
            return Err(PyValueError::new_err(format!(
                "step: states must be {n} × {dim}, actions {n} × 4 and ok {n} values; got {}, {} and {} values",
                s.len(),
                a.len(),
                o.len()
            )));
        }
        let envs = &self.envs;
        // Chunks of whole lane groups (8 envs), one or a few per thread.
        let per = n.div_ceil(self.threads).div_ceil(8) * 8;
        let r = py.detach(|| {
            if self.threads == 1 || n < SERIAL_BELOW {
                return envs.step(0, s, a, o);
            }
            s.par_chunks_mut(per * dim)
                .zip(a.par_chunks(per * 4))
                .zip(o.par_chunks_mut(per))
                .enumerate()
                .try_for_each(|(k, ((s, a), o))| envs.step(k * per, s, a, o))
        });
        r.map_err(value_error)
    }

    /// One env-step of every env in one pass per chunk of envs, in place, with the GIL released:
    /// the normalised actions `actions` (num_envs × 4, float32) are clipped to [−1, 1] and
    /// scaled, `offset + scale·a` (physical units; a NaN stays NaN and is not flown), the
    /// states advance one action period (`step`), then `obs`, `reward`, `terminated` and
    /// `distance` are written as `observe` writes them against the reference `p_ref`, `v_ref`
    /// of the step's end.
    #[pyo3(signature = (states, actions, ok, offset, scale, p_ref, v_ref, obs, reward, terminated, distance, max_distance, min_cos_tilt))]
    #[allow(clippy::too_many_arguments)]
    fn step_observe(
        &mut self,
        py: Python<'_>,
        mut states: PyReadwriteArray2<'_, f64>,
        actions: PyReadonlyArray2<'_, f32>,
        mut ok: PyReadwriteArray1<'_, bool>,
        offset: [f64; 4],
        scale: [f64; 4],
        p_ref: PyReadonlyArray2<'_, f64>,
        v_ref: PyReadonlyArray2<'_, f64>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut reward: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut distance: PyReadwriteArray1<'_, f64>,
        max_distance: f64,
        min_cos_tilt: f64,
    ) -> PyResult<()> {
        let n = self.envs.len();
        let dim = self.envs.dim();
        let contiguous =
            |what: &str| PyValueError::new_err(format!("{what} must be a C-contiguous array"));
        let x = states.as_slice_mut().map_err(|_| contiguous("states"))?;
        let a = actions
            .as_slice()
            .map_err(|_| contiguous("actions (float32)"))?;
        let okv = ok.as_slice_mut().map_err(|_| contiguous("ok"))?;
        let pr = p_ref.as_slice().map_err(|_| contiguous("p_ref"))?;
        let vr = v_ref.as_slice().map_err(|_| contiguous("v_ref"))?;
        let o = obs.as_slice_mut().map_err(|_| contiguous("obs"))?;
        let rw = reward.as_slice_mut().map_err(|_| contiguous("reward"))?;
        let te = terminated
            .as_slice_mut()
            .map_err(|_| contiguous("terminated"))?;
        let di = distance
            .as_slice_mut()
            .map_err(|_| contiguous("distance"))?;
        if x.len() != n * dim
            || a.len() != n * 4
            || okv.len() != n
            || pr.len() != n * 3
            || vr.len() != n * 3
            || o.len() != n * 18
            || rw.len() != n
            || te.len() != n
            || di.len() != n
        {
            return Err(PyValueError::new_err(format!(
                "step_observe: states must be {n} × {dim}, actions {n} × 4, p_ref and v_ref {n} × 3, obs {n} × 18, ok, reward, terminated and distance {n} values"
            )));
        }
        let b = Bounds {
            max_distance,
            min_cos_tilt,
        };
        let envs = &self.envs;
        let phys = &mut self.scratch;
        let per = if self.threads == 1 || n < SERIAL_BELOW {
            n
        } else {
            n.div_ceil(self.threads).div_ceil(8) * 8
        };
        let r = py.detach(|| {
            x.par_chunks_mut(per * dim)
                .zip(a.par_chunks(per * 4))
                .zip(phys.par_chunks_mut(per * 4))
                .zip(okv.par_chunks_mut(per))
                .zip(o.par_chunks_mut(per * 18))
                .zip(rw.par_chunks_mut(per))
                .zip(te.par_chunks_mut(per))
                .zip(di.par_chunks_mut(per))
                .enumerate()
                .try_for_each(|(k, (((((((x, a), ph), okc), o), rw), te), di))| {
                    for (p, v) in ph.chunks_exact_mut(4).zip(a.chunks_exact(4)) {
                        for j in 0..4 {
                            p[j] = offset[j] + scale[j] * f64::from(v[j]).clamp(-1.0, 1.0);
                        }
                    }
                    let first = k * per;
                    envs.step(first, x, ph, okc)?;
                    observe_rows(x, dim, first, pr, vr, okc, &b, o, rw, te, di);
                    Ok::<(), quadsim::sim::vector::VectorError>(())
                })
        });
        r.map_err(value_error)
    }

    /// Observations, rewards and terminations of every env (or of the envs `index`), in place:
    /// `obs` (num_envs × 18, float32) gets p − p_ref (3), v − v_ref (3), the rotation matrix body
    /// → world row by row (9) and the body rates (3), each clipped to ±100; `reward` gets
    /// 1 − ‖p − p_ref‖ − 0.1·‖v − v_ref‖ − 0.05·‖ω‖; `terminated` is set where the state is not
    /// finite or `ok` is false (their observation and reward are 0), the distance exceeds
    /// `max_distance` [m], the body z axis tilts more than acos(`min_cos_tilt`) or z ≤ 0;
    /// `distance` gets ‖p − p_ref‖. The GIL is released meanwhile.
    #[pyo3(signature = (states, p_ref, v_ref, ok, obs, reward, terminated, distance, max_distance, min_cos_tilt, index=None))]
    #[allow(clippy::too_many_arguments)]
    fn observe(
        &self,
        py: Python<'_>,
        states: PyReadonlyArray2<'_, f64>,
        p_ref: PyReadonlyArray2<'_, f64>,
        v_ref: PyReadonlyArray2<'_, f64>,
        ok: PyReadonlyArray1<'_, bool>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut reward: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut distance: PyReadwriteArray1<'_, f64>,
        max_distance: f64,
        min_cos_tilt: f64,
        index: Option<PyReadonlyArray1<'_, i64>>,
    ) -> PyResult<()> {
        let n = self.envs.len();
        let dim = self.envs.dim();
        let contiguous =
            |what: &str| PyValueError::new_err(format!("{what} must be a C-contiguous array"));
        let x = states.as_slice().map_err(|_| contiguous("states"))?;
        let pr = p_ref.as_slice().map_err(|_| contiguous("p_ref"))?;
        let vr = v_ref.as_slice().map_err(|_| contiguous("v_ref"))?;
        let okv = ok.as_slice().map_err(|_| contiguous("ok"))?;
        let o = obs.as_slice_mut().map_err(|_| contiguous("obs"))?;
        let rw = reward.as_slice_mut().map_err(|_| contiguous("reward"))?;
        let te = terminated
            .as_slice_mut()
            .map_err(|_| contiguous("terminated"))?;
        let di = distance
            .as_slice_mut()
            .map_err(|_| contiguous("distance"))?;
        if x.len() != n * dim
            || pr.len() != n * 3
            || vr.len() != n * 3
            || okv.len() != n
            || o.len() != n * 18
            || rw.len() != n
            || te.len() != n
            || di.len() != n
        {
            return Err(PyValueError::new_err(format!(
                "observe: states must be {n} × {dim}, p_ref and v_ref {n} × 3, obs {n} × 18, ok, reward, terminated and distance {n} values"
            )));
        }
        let b = Bounds {
            max_distance,
            min_cos_tilt,
        };
        if let Some(index) = index {
            let index = index.as_array();
            for &i in index.iter() {
                let i = usize::try_from(i).ok().filter(|&i| i < n).ok_or_else(|| {
                    PyValueError::new_err(format!("observe: env {i} does not exist"))
                })?;
                let (r, t, d) = observe_one(
                    &x[i * dim..(i + 1) * dim],
                    &pr[i * 3..i * 3 + 3],
                    &vr[i * 3..i * 3 + 3],
                    okv[i],
                    &b,
                    &mut o[i * 18..(i + 1) * 18],
                );
                (rw[i], te[i], di[i]) = (r, t, d);
            }
            return Ok(());
        }
        py.detach(|| observe_rows(x, dim, 0, pr, vr, okv, &b, o, rw, te, di));
        Ok(())
    }
}

/// What `observe` needs besides the states: the reference and the termination bounds.
struct Bounds {
    max_distance: f64,
    min_cos_tilt: f64,
}

/// Observation, reward and termination of one env (see `VectorKernel::observe`).
#[inline]
fn observe_one(
    x: &[f64],
    p_ref: &[f64],
    v_ref: &[f64],
    ok: bool,
    b: &Bounds,
    obs: &mut [f32],
) -> (f64, bool, f64) {
    let ep = [x[0] - p_ref[0], x[1] - p_ref[1], x[2] - p_ref[2]];
    let ev = [x[3] - v_ref[0], x[4] - v_ref[1], x[5] - v_ref[2]];
    let (w, qx, qy, qz) = (x[6], x[7], x[8], x[9]);
    let r = [
        1.0 - 2.0 * (qy * qy + qz * qz),
        2.0 * (qx * qy - w * qz),
        2.0 * (qx * qz + w * qy),
        2.0 * (qx * qy + w * qz),
        1.0 - 2.0 * (qx * qx + qz * qz),
        2.0 * (qy * qz - w * qx),
        2.0 * (qx * qz - w * qy),
        2.0 * (qy * qz + w * qx),
        1.0 - 2.0 * (qx * qx + qy * qy),
    ];
    let rates = [x[10], x[11], x[12]];
    let norm = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let dist = norm(&ep);
    let reward = 1.0 - dist - 0.1 * norm(&ev) - 0.05 * norm(&rates);
    let finite = ok && x.iter().fold(true, |f, v| f & v.is_finite());
    let obs: &mut [f32; 18] = obs.try_into().expect("18 observations per env");
    if finite {
        let clip = |v: f64| v.clamp(-OBS_BOUND, OBS_BOUND) as f32;
        for j in 0..3 {
            obs[j] = clip(ep[j]);
            obs[3 + j] = clip(ev[j]);
            obs[15 + j] = clip(rates[j]);
        }
        for j in 0..9 {
            obs[6 + j] = r[j] as f32;
        }
    } else {
        // Zero for a failed env.
        obs.fill(0.0);
    }
    let terminated = !finite || dist > b.max_distance || r[8] < b.min_cos_tilt || x[2] <= 0.0;
    (if finite { reward } else { 0.0 }, terminated, dist)
}

/// [`observe_one`] for the contiguous envs `first..first + ok.len()`: `x` and the outputs hold
/// just those envs' rows, `p_ref` and `v_ref` every env's.
#[allow(clippy::too_many_arguments)]
fn observe_rows(
    x: &[f64],
    dim: usize,
    first: usize,
    p_ref: &[f64],
    v_ref: &[f64],
    ok: &[bool],
    b: &Bounds,
    obs: &mut [f32],
    reward: &mut [f64],
    terminated: &mut [bool],
    distance: &mut [f64],
) {
    for j in 0..ok.len() {
        let i = first + j;
        (reward[j], terminated[j], distance[j]) = observe_one(
            &x[j * dim..(j + 1) * dim],
            &p_ref[i * 3..i * 3 + 3],
            &v_ref[i * 3..i * 3 + 3],
            ok[j],
            b,
            &mut obs[j * 18..(j + 1) * 18],
        );
    }
}

/// The bound of every observation component: positions and velocities in m and m/s, rates in
/// rad/s beyond it are clipped (an env that far out has terminated).
const OBS_BOUND: f64 = 100.0;

/// Registers the kernel.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<VectorKernel>()
}
