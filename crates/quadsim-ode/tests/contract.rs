//! The public contract of docs/ARCHITECTURE.md, compiled from an outside crate exactly as written there:
//! if a name or signature changes, this file stops compiling.

use quadsim_ode::{euler, ode45, rk4, Event, Ode45Options, OdeError, OdeSystem, Solution, Stats};

// pub trait OdeSystem { fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]); }
struct Falling;
impl OdeSystem for Falling {
    fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = y[1];
        dydt[1] = -9.81;
    }
}

// The solvers' signatures, exactly as docs/ARCHITECTURE.md writes them (with S = Falling).
type FixedStep = fn(&Falling, f64, f64, &[f64], usize) -> Result<Solution, OdeError>;
type Adaptive = fn(&Falling, &[f64], &[f64], &Ode45Options) -> Result<Solution, OdeError>;

#[test]
fn contract_signatures() {
    let e: FixedStep = euler::<Falling>;
    let r: FixedStep = rk4::<Falling>;
    let o: Adaptive = ode45::<Falling>;
    // ?Sized systems: trait objects work.
    let dynsys: &dyn OdeSystem = &Falling;
    let _ = ode45(dynsys, &[0.0, 1.0], &[0.0, 0.0], &Ode45Options::default()).unwrap();
    // Every Fn(f64, &[f64], &mut [f64]) is an OdeSystem.
    let closure = |_t: f64, y: &[f64], d: &mut [f64]| d[0] = -y[0];
    let _ = euler(&closure, 0.0, 1.0, &[1.0], 10).unwrap();

    // Ode45Options::default() is MATLAB's defaults.
    let d = Ode45Options::default();
    assert_eq!(d.rel_tol, 1e-3);
    assert_eq!(d.abs_tol, quadsim_ode::AbsTol::Scalar(1e-6));
    assert_eq!(d.refine, 4);
    assert_eq!(d.max_step, None);
    assert_eq!(d.initial_step, None);

    for sol in [
        e(&Falling, 0.0, 1.0, &[1.0, 0.0], 10).unwrap(),
        r(&Falling, 0.0, 1.0, &[1.0, 0.0], 10).unwrap(),
        o(&Falling, &[0.0, 1.0], &[1.0, 0.0], &d).unwrap(),
    ] {
        // Solution: t() -> &[f64]; y(i) -> &[f64]; dim(); stats() -> &Stats; events() -> &[Event].
        let t: &[f64] = sol.t();
        let y: &[f64] = sol.y(0);
        let dim: usize = sol.dim();
        let stats: &Stats = sol.stats();
        let events: &[Event] = sol.events();
        assert_eq!(t[0], 0.0);
        assert_eq!(y, &[1.0, 0.0]);
        assert_eq!(dim, 2);
        // Stats: successful_steps, failed_attempts, function_evaluations (all usize).
        let (_a, _b, _c): (usize, usize, usize) = (
            stats.successful_steps,
            stats.failed_attempts,
            stats.function_evaluations,
        );
        assert!(events.is_empty());
    }
    // eval(t) (dense output, where kept).
    let sol = o(&Falling, &[0.0, 1.0], &[1.0, 0.0], &d).unwrap();
    let v: Vec<f64> = sol.eval(0.5).unwrap();
    assert!((v[0] - (1.0 - 0.5 * 9.81 * 0.25)).abs() < 1e-12);
}
