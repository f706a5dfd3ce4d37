//! `tct neuron`: one Izhikevich neuron at a constant current, with the brain's own integration
//! code (`tct_brain::neuron`).

use anyhow::bail;
use clap::Args;
use std::io::Write;
use tct_brain::{IzhikevichParams, NeuronType};

/// The options of `tct neuron`.
#[derive(Debug, Args)]
pub struct NeuronArgs {
    /// Izhikevich (2003) type: RS, IB, CH, FS, LTS, TC, RZ.
    #[arg(long = "type", value_name = "TYPE", default_value = "RS")]
    kind: String,
    /// Constant input current I of the model, mV/ms (`v' = 0.04v² + 5v + 140 − u + I`, v in mV,
    /// t in ms; every type fires at 10).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    current: f32,
    /// Simulated time, ms.
    #[arg(long, default_value_t = 1000.0)]
    ms: f64,
    /// Override a, 1/ms.
    #[arg(long)]
    a: Option<f32>,
    /// Override b.
    #[arg(long)]
    b: Option<f32>,
    /// Override c, mV.
    #[arg(long, allow_negative_numbers = true)]
    c: Option<f32>,
    /// Override d, mV/ms.
    #[arg(long)]
    d: Option<f32>,
}

/// Runs `tct neuron`: the spike times in ms, one per line.
pub fn run(a: NeuronArgs) -> anyhow::Result<()> {
    let Some(kind) = NeuronType::from_name(&a.kind) else {
        let names: Vec<_> = NeuronType::ALL.iter().map(|t| t.name()).collect();
        bail!("unknown neuron type {:?}; one of {}", a.kind, names.join(", "));
    };
    if !(a.ms > 0.0 && a.ms <= 1e7) {
        bail!("--ms must be in (0, 1e7]");
    }
    let base = kind.params();
    let p = IzhikevichParams {
        a: a.a.unwrap_or(base.a),
        b: a.b.unwrap_or(base.b),
        c: a.c.unwrap_or(base.c),
        d: a.d.unwrap_or(base.d),
    };
    if ![p.a, p.b, p.c, p.d, a.current].iter().all(|x| x.is_finite()) {
        bail!("parameters and current must be finite");
    }
    if p.c >= tct_brain::neuron::V_PEAK_MV {
        bail!(
            "--c {}: the reset must lie below the {} mV spike peak (or the neuron fires at every step)",
            p.c,
            tct_brain::neuron::V_PEAK_MV
        );
    }
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for t in tct_brain::neuron::spike_times(&p, a.current, a.ms, tct_interfaces::DT_MS) {
        writeln!(out, "{t}")?;
    }
    out.flush()?;
    Ok(())
}
