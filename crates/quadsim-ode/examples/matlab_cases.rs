//! Prints, as JSON, the ode45 (and euler/rk4) runs of the MATLAB cases the solver's tests use
//! (`tests/ode45_matlab.rs`, `tests/events.rs`), every number as its IEEE-754 bits, so that
//! another implementation or binding of the same solver (the Python package's tests,
//! `python/tests/test_ode.py`) can be checked against them bit for bit.
//!
//! Each case: `name`, `problem` (the right-hand side, named), `tspan`, `y0`, `options`, and the
//! result `t`, `y` (row-major), `stats`, `events` (t, y, index). Run with
//! `cargo run -q -p quadsim-ode --example matlab_cases`.

use quadsim_ode::{
    euler, ode45, ode45_events, rk4, AbsTol, Direction, EventSpec, Events, Ode45Options, Solution,
};

fn linear(t: f64, y: &[f64], d: &mut [f64]) {
    d[0] = -2.0 * y[0] + t;
}

fn vdp(_t: f64, y: &[f64], d: &mut [f64]) {
    d[0] = y[1];
    d[1] = (1.0 - y[0] * y[0]) * y[1] - y[0];
}

fn grow(_t: f64, y: &[f64], d: &mut [f64]) {
    d[0] = y[0];
}

fn two(t: f64, y: &[f64], d: &mut [f64]) {
    d[0] = -2.0 * y[0] + t;
    d[1] = -0.5 * y[1];
}

fn ball(_t: f64, y: &[f64], d: &mut [f64]) {
    d[0] = y[1];
    d[1] = -9.81;
}

fn bits(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| x.to_bits().to_string()).collect();
    format!("[{}]", s.join(","))
}

struct Case {
    name: String,
    problem: &'static str,
    method: &'static str,
    tspan: Vec<f64>,
    y0: Vec<f64>,
    /// (rtol, atol per component or one, max_step, initial_step, refine) as JSON.
    options: String,
    sol: Solution,
}

fn opt_json(o: &Ode45Options) -> String {
    let atol = match &o.abs_tol {
        AbsTol::Scalar(a) => bits(&[*a]),
        AbsTol::PerComponent(v) => bits(v),
    };
    let opt = |v: Option<f64>| v.map_or("null".to_string(), |x| x.to_bits().to_string());
    format!(
        "{{\"rtol\":{},\"atol\":{atol},\"atol_scalar\":{},\"max_step\":{},\"initial_step\":{},\"refine\":{}}}",
        o.rel_tol.to_bits(),
        matches!(o.abs_tol, AbsTol::Scalar(_)),
        opt(o.max_step),
        opt(o.initial_step),
        o.refine
    )
}

fn main() {
    let mut cases = Vec::new();
    let mut add_ode45 = |name: &str,
                         problem: &'static str,
                         f: fn(f64, &[f64], &mut [f64]),
                         tspan: Vec<f64>,
                         y0: Vec<f64>,
                         o: Ode45Options| {
        let sol = ode45(&f, &tspan, &y0, &o).expect("the MATLAB cases integrate");
        cases.push(Case {
            name: name.into(),
            problem,
            method: "ode45",
            tspan,
            y0,
            options: opt_json(&o),
            sol,
        });
    };
    let d = Ode45Options::default;
    add_ode45(
        "linear published",
        "linear",
        linear,
        vec![0.0, 10.0],
        vec![0.0],
        d(),
    );
    for refine in [1usize, 2, 7] {
        add_ode45(
            &format!("linear refine {refine}"),
            "linear",
            linear,
            vec![0.0, 10.0],
            vec![0.0],
            Ode45Options { refine, ..d() },
        );
    }
    let tspan: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
    add_ode45("linear long tspan", "linear", linear, tspan, vec![0.0], d());
    add_ode45(
        "linear three points",
        "linear",
        linear,
        vec![0.0, 5.0, 10.0],
        vec![0.0],
        d(),
    );
    for rtol in [1e-2, 1e-3, 1e-6, 1e-9] {
        let o = Ode45Options {
            rel_tol: rtol,
            abs_tol: AbsTol::Scalar(rtol * 1e-3),
            ..d()
        };
        add_ode45(
            &format!("vdp rtol {rtol:e}"),
            "vdp",
            vdp,
            vec![0.0, 20.0],
            vec![2.0, 0.0],
            o,
        );
    }
    let y10 = 10.0 / 2.0 - 0.25 + 0.25 * (-20.0f64).exp();
    let tight = Ode45Options {
        rel_tol: 1e-8,
        abs_tol: AbsTol::Scalar(1e-10),
        ..d()
    };
    add_ode45(
        "linear backwards",
        "linear",
        linear,
        vec![10.0, 0.0],
        vec![y10],
        tight.clone(),
    );
    add_ode45(
        "grow backwards",
        "grow",
        grow,
        vec![2.0, 0.0],
        vec![2f64.exp()],
        tight,
    );
    add_ode45(
        "linear max_step",
        "linear",
        linear,
        vec![0.0, 10.0],
        vec![0.0],
        Ode45Options {
            max_step: Some(0.05),
            ..d()
        },
    );
    add_ode45(
        "linear initial_step",
        "linear",
        linear,
        vec![0.0, 10.0],
        vec![0.0],
        Ode45Options {
            initial_step: Some(1e-3),
            ..d()
        },
    );
    add_ode45(
        "two per-component atol",
        "two",
        two,
        vec![0.0, 3.0],
        vec![0.0, 1.0],
        Ode45Options {
            abs_tol: AbsTol::PerComponent(vec![1e-6, 1e-1]),
            rel_tol: 1e-6,
            ..d()
        },
    );
    // Events: a falling ball stops at the ground (terminal, falling).
    let ev = Events::new(
        |_t: f64, y: &[f64], g: &mut [f64]| g[0] = y[0],
        vec![EventSpec {
            terminal: true,
            direction: Direction::Falling,
        }],
    );
    let sol = ode45_events(&ball, &[0.0, 100.0], &[10.0, 0.0], &d(), &ev).expect("ball");
    cases.push(Case {
        name: "ball terminal event".into(),
        problem: "ball",
        method: "ode45",
        tspan: vec![0.0, 100.0],
        y0: vec![10.0, 0.0],
        options: opt_json(&d()),
        sol,
    });
    // The lab's fixed-step methods on its grid.
    for (method, n) in [("euler", 100usize), ("rk4", 100)] {
        let sol = if method == "euler" {
            euler(&linear, 0.0, 5.0, &[0.0], n)
        } else {
            rk4(&linear, 0.0, 5.0, &[0.0], n)
        }
        .expect("fixed");
        cases.push(Case {
            name: format!("linear {method} {n}"),
            problem: "linear",
            method,
            tspan: vec![0.0, 5.0],
            y0: vec![0.0],
            options: format!("{{\"steps\":{n}}}"),
            sol,
        });
    }
    let out: Vec<String> = cases
        .iter()
        .map(|c| {
            let s = c.sol.stats();
            let events: Vec<String> = c
                .sol
                .events()
                .iter()
                .map(|e| format!("{{\"t\":{},\"y\":{},\"index\":{}}}", e.t.to_bits(), bits(&e.y), e.index))
                .collect();
            format!(
                "{{\"name\":\"{}\",\"problem\":\"{}\",\"method\":\"{}\",\"tspan\":{},\"y0\":{},\"options\":{},\"t\":{},\"y\":{},\"stats\":[{},{},{}],\"events\":[{}]}}",
                c.name, c.problem, c.method, bits(&c.tspan), bits(&c.y0), c.options, bits(c.sol.t()), bits(c.sol.y_flat()),
                s.successful_steps, s.failed_attempts, s.function_evaluations, events.join(",")
            )
        })
        .collect();
    println!("{{\"cases\":[\n{}\n]}}", out.join(",\n"));
}
