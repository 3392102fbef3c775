//! Runs any FMI 2.0 Co-Simulation FMU from start to stop and prints its
//! outputs as CSV.
//!
//! ```text
//! cargo run -p fmi-import --example run -- MODEL.fmu [STOP [STEP]] [--python PYTHON]
//! ```
//!
//! `--python` prepares the given interpreter for pythonfmu FMUs (PYTHONHOME,
//! PYTHONPATH, libpython preloaded).

use fmi_import::{Fmu, PythonRuntime, StepStatus};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(i) = args.iter().position(|a| a == "--python") {
        let python = args.get(i + 1).ok_or("--python needs a path")?.clone();
        args.drain(i..i + 2);
        let rt = PythonRuntime::query(&python)?;
        for (key, value) in rt.environment() {
            // Single-threaded here, before anything reads the environment.
            std::env::set_var(key, value);
        }
        rt.preload()?;
    }
    let path = args
        .first()
        .ok_or("usage: run MODEL.fmu [STOP [STEP]] [--python PYTHON]")?;
    let fmu = Fmu::open(path)?;
    let md = fmu.description();
    let de = md.default_experiment.unwrap_or_default();
    let start = de.start_time.unwrap_or(0.0);
    let stop: f64 = match args.get(1) {
        Some(s) => s.parse()?,
        None => de.stop_time.unwrap_or(start + 1.0),
    };
    let step: f64 = match args.get(2) {
        Some(s) => s.parse()?,
        None => de.step_size.unwrap_or((stop - start) / 100.0),
    };

    let outputs: Vec<_> = md.output_variables().collect();
    let real: Vec<_> = outputs
        .iter()
        .filter(|v| v.value_type == fmi_import::ValueType::Real)
        .collect();
    let vrs: Vec<u32> = real.iter().map(|v| v.value_reference).collect();
    let inst = fmu.instantiate_with_logger("run", false, false, |r| {
        eprintln!(
            "[{}] {} {}: {}",
            r.instance, r.status, r.category, r.message
        )
    })?;
    inst.initialize(start, Some(stop))?;

    print!("time");
    for v in &real {
        print!(",{}", v.name);
    }
    println!();
    let mut values = vec![0.0; vrs.len()];
    let mut t = start;
    let print_row = |t: f64, values: &[f64]| {
        print!("{t}");
        for x in values {
            print!(",{x}");
        }
        println!();
    };
    inst.get_real_into(&vrs, &mut values)?;
    print_row(t, &values);
    let n = ((stop - start) / step).round() as u64;
    for k in 1..=n {
        let status = inst.do_step(t, step, true)?;
        if status == StepStatus::Discard {
            let t_end = inst.last_successful_time()?;
            inst.get_real_into(&vrs, &mut values)?;
            print_row(t_end, &values);
            eprintln!(
                "discarded at t={t_end} (terminated: {})",
                inst.terminated()?
            );
            break;
        }
        t = start + k as f64 * step;
        inst.get_real_into(&vrs, &mut values)?;
        print_row(t, &values);
    }
    Ok(())
}
