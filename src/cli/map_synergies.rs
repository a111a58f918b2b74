//! `graspkit map-synergies`: human synergies mapped onto a robot hand; JSON, and a
//! synergy file with `--out`.
use anyhow::Context;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Human hand: a built-in name or a hand file.
    #[arg(long, default_value = "paradigmatic")]
    human: String,
    /// Human posture: santello_mean or comma-separated joint values (rad).
    #[arg(long, default_value = "santello_mean", allow_hyphen_values = true)]
    human_q: String,
    /// Human synergy set: santello or a synergy file (YAML/JSON).
    #[arg(long, default_value = "santello")]
    human_synergies: String,
    /// Number of human synergies to map (the first N; default all).
    #[arg(long)]
    synergies: Option<usize>,
    /// Robot hand: a built-in name or a hand file.
    #[arg(long)]
    robot: String,
    /// Robot posture: comma-separated joint values (rad).
    #[arg(long, allow_hyphen_values = true)]
    robot_q: String,
    /// Human reference points finger:link:alpha,... (finger index or name; link
    /// index or `tip`); default: the fingertips.
    #[arg(long)]
    human_points: Option<String>,
    /// Robot reference points, as --human-points; default: the fingertips.
    #[arg(long)]
    robot_points: Option<String>,
    /// Mapping method: sphere (rigid motion and scaling of the virtual sphere) or
    /// transformation (linearised homogeneous transformation).
    #[arg(long, default_value = "sphere")]
    method: graspkit::mapping::MappingMethod,
    /// Write the mapped synergies to this synergy file (.yaml, or .json), loadable
    /// as `synergies: {file: PATH}` by scenarios and the node.
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    use graspkit::formats::synergy_file::synergy_file_text;
    use graspkit::report::mapping::{run_mapping, MapOptions};
    let opts = MapOptions {
        human: a.human,
        human_q: a.human_q,
        human_synergies: a.human_synergies,
        synergies: a.synergies,
        robot: a.robot,
        robot_q: a.robot_q,
        human_points: a.human_points,
        robot_points: a.robot_points,
        method: a.method,
    };
    let run = run_mapping(&opts)?;
    if let Some(path) = &a.out {
        let json_format = path.extension().is_some_and(|e| e == "json");
        let header = format!(
            "Synergies of hand `{}` mapped from `{}` ({} synergies of {}, posture {}) by\n`graspkit map-synergies --method {}`; q0 = the robot posture of the mapping.\nscale k = {}",
            run.robot_name,
            opts.human,
            run.synergies.nz(),
            opts.human_synergies,
            opts.human_q,
            opts.method.name(),
            run.report["scale"]
        );
        let text = synergy_file_text(&run.robot_name, &run.synergies, &header, json_format);
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    println!("{}", serde_json::to_string_pretty(&run.report)?);
    Ok(())
}
