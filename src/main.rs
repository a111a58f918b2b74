//! The `graspkit` command line.

use anyhow::Context;
use clap::{Parser, Subcommand};
use graspkit::io::scenario::Scenario;
use std::path::PathBuf;
use std::process::ExitCode;

/// Joint states analysed ahead by `replay` on its second thread.
const PREFETCH_DEPTH: usize = 192;

#[derive(Parser)]
#[command(
    name = "graspkit",
    version,
    about = "Grasp analysis for robotic and human hands (SynGrasp-compatible)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Analyse a grasp scenario and print the results as one JSON object.
    Analyze {
        /// Scenario file (JSON, the format of shared/reference/README.md).
        scenario: PathBuf,
        /// Pretty-print the JSON.
        #[arg(long)]
        pretty: bool,
    },
    /// Optimise the contact forces of a scenario (its `force` block: mu, fmin,
    /// fmax, w) and print them as one JSON object. An infeasible problem is a
    /// result: `"status": "infeasible"`, exit status 0.
    Optimize {
        /// Scenario file.
        scenario: PathBuf,
        /// Objective: margin, min_normal or min_torque.
        #[arg(long, default_value = "margin")]
        objective: graspkit::optimize::ForceObjective,
        /// Particular solution of G λ = −w: grasp_stiffness, contact_stiffness or
        /// pseudo_inverse (SynGrasp's).
        #[arg(long, default_value = "grasp_stiffness")]
        particular: graspkit::optimize::ParticularSolution,
        /// Safety angle of min_normal and min_torque, radians (default 5°).
        #[arg(long)]
        safety_angle: Option<f64>,
        /// Soft-finger torsional coefficient, in the hand model's length unit.
        #[arg(long)]
        torsional_coefficient: Option<f64>,
        /// Pretty-print the JSON.
        #[arg(long)]
        pretty: bool,
    },
    /// Time each stage of one update for a scenario; prints medians in ns as JSON.
    Bench {
        /// Scenario file.
        scenario: PathBuf,
        /// Number of timed updates.
        #[arg(long, default_value_t = 2000)]
        iterations: usize,
    },
    /// Plan grasps: pregrasps around an object, close the hand, rank by a metric.
    Plan(PlanArgs),
    /// Draw a scenario's hand, grasp and analysis results as SVG or PNG.
    Plot(PlotArgs),
    /// Map human synergies onto a robot hand through a virtual object (SynGrasp's
    /// SGmappingExample); prints JSON, `--out` writes a synergy file.
    MapSynergies(MapArgs),
    /// Run the ROS 2 node (domain from ROS_DOMAIN_ID; DDS on loopback by default).
    Node {
        /// Node configuration (YAML); default: the built-in config/node.yaml.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Node name (overrides `node_name` of the config).
        #[arg(long)]
        node_name: Option<String>,
        /// Network interface address DDS may use (repeatable; default 127.0.0.1).
        #[arg(long = "network", default_value = "127.0.0.1")]
        networks: Vec<std::net::IpAddr>,
        /// Record every input used and every output published to this MCAP file
        /// (ros2 profile, zstd chunks flushed every 0.5 s).
        #[arg(long)]
        record: Option<PathBuf>,
    },
    /// Replay joint states and contact reports of an MCAP recording (graspkit's, or a
    /// rosbag2 MCAP bag: a directory with metadata.yaml, or a bare .mcap) through the
    /// node's pipeline, offline; prints a summary.
    Replay(ReplayArgs),
}

#[derive(clap::Args)]
struct ReplayArgs {
    /// The recording: an .mcap file or a rosbag2 directory.
    input: PathBuf,
    /// Node configuration (topics, hand, rates); default: the config recorded in the
    /// file's metadata, else the built-in config/node.yaml.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Write the inputs used and the results (GraspState, object wrench, markers) to
    /// this MCAP file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Play at the recorded timing scaled by this factor.
    #[arg(long, conflicts_with = "fast")]
    rate: Option<f64>,
    /// As fast as possible (the default unless --rate is given).
    #[arg(long)]
    fast: bool,
    /// Analyse on one thread (by default joint states read ahead are analysed on a
    /// second thread; the results are the same).
    #[arg(long)]
    sequential: bool,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Play the inputs and results on ROS 2 topics (the config's topics, types and
    /// QoS; domain from ROS_DOMAIN_ID; DDS on loopback by default) at the recorded
    /// timing scaled by --rate (default 1). Refused with --fast.
    #[arg(long)]
    publish: bool,
    /// With --publish: first wait until this many subscriptions in total are matched
    /// over the published topics (one per subscriber per topic).
    #[arg(long, default_value_t = 0, requires = "publish")]
    wait_subscribers: usize,
    /// With --wait-subscribers: give up after this many seconds.
    #[arg(long, default_value_t = 10.0, requires = "publish")]
    wait_timeout: f64,
    /// With --publish: wait this many seconds before the first message (after
    /// --wait-subscribers), for example for late discovery.
    #[arg(long, default_value_t = 0.0, requires = "publish")]
    delay: f64,
    /// With --publish: also publish /clock (rosgraph_msgs/Clock) with the recorded
    /// time, for nodes with use_sim_time.
    #[arg(long, requires = "publish")]
    clock: bool,
    /// With --publish: put this absolute name before every published topic except
    /// /clock (e.g. /replay: /replay/joint_states, /replay/grasp/state).
    #[arg(long, requires = "publish")]
    topic_prefix: Option<String>,
    /// With --publish: network interface address DDS may use (repeatable; default
    /// 127.0.0.1).
    #[arg(long = "network", default_value = "127.0.0.1", requires = "publish")]
    networks: Vec<std::net::IpAddr>,
}

#[derive(clap::Args)]
struct PlanArgs {
    /// Hand: a built-in name or a hand file.
    #[arg(long)]
    hand: String,
    /// Object: box:X,Y,Z, sphere:R or cylinder:R,H (hand length unit), a mesh
    /// (FILE.obj, FILE.stl) or an object file (FILE.yaml, FILE.json).
    #[arg(long)]
    object: String,
    /// Number of pregrasps.
    #[arg(long, default_value_t = 100)]
    samples: usize,
    /// Metric to rank by: min_singular_value, isotropy, ellipsoid_volume,
    /// dist_singular, uniformity, epsilon, force_margin (or MSVG, GII, MEV, DTSC,
    /// UOT, margin).
    #[arg(long, default_value = "isotropy")]
    metric: String,
    /// RNG seed (the same seed gives the same plan).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Friction coefficient for ε and the force margin.
    #[arg(long, default_value_t = 0.5)]
    mu: f64,
    /// Minimum normal force for the force margin.
    #[arg(long, default_value_t = 1.0)]
    fmin: f64,
    /// Maximum contact force for the force margin.
    #[arg(long, default_value_t = 30.0)]
    fmax: f64,
    /// Joint increment while closing (rad).
    #[arg(long, default_value_t = 0.02)]
    step: f64,
    /// Write the JSON here instead of standard output.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Draw the best grasp (four views) to this file (.svg or .png).
    #[arg(long)]
    figure: Option<PathBuf>,
}

#[derive(clap::Args)]
struct MapArgs {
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

fn map_synergies(a: MapArgs) -> anyhow::Result<()> {
    use graspkit::io::mapping::{run_mapping, synergy_file_text, MapOptions};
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

#[derive(clap::Args)]
struct PlotArgs {
    /// Scenario file.
    scenario: PathBuf,
    /// Output image; the extension picks the format (.svg or .png).
    #[arg(long)]
    out: PathBuf,
    /// Views, comma-separated: iso, front, top, side, or all (a 2×2 grid).
    #[arg(long, default_value = "iso")]
    view: String,
    /// What to draw, comma-separated: hand, frames, contacts, cones, forces,
    /// given_forces, object, motion, manipulability, synergy, or all.
    #[arg(long, default_value = "hand,contacts,object")]
    show: String,
    /// Objective of the optimal forces drawn by `forces`: margin, min_normal or
    /// min_torque (as `graspkit optimize`).
    #[arg(long, default_value = "margin")]
    objective: graspkit::optimize::ForceObjective,
    /// The planner's object shape drawn at the object centre: box:X,Y,Z,
    /// sphere:R or cylinder:R,H (hand length unit).
    #[arg(long)]
    object: Option<String>,
    /// Synergy activation of `synergy`, comma-separated (default: the scenario's
    /// delta_zr, else the first synergy at 1).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    z: Option<Vec<f64>>,
    /// Image size WIDTHxHEIGHT in pixels (default 1100x800, 1500x1150 for several views).
    #[arg(long)]
    size: Option<String>,
}

fn plot(a: PlotArgs) -> anyhow::Result<()> {
    use graspkit::plot::{parse_show, parse_size, parse_views, ImageFormat, PlotOptions};
    // Check every argument before the (slower) analysis.
    let format = ImageFormat::from_path(&a.out)?;
    let views = parse_views(&a.view).context("--view")?;
    let show = parse_show(&a.show).context("--show")?;
    let size = a.size.as_deref().map(parse_size).transpose()?;
    let object = match &a.object {
        Some(spec) => Some(
            graspkit::object::GraspObject::parse(spec)
                .context("--object")?
                .kind,
        ),
        None => None,
    };
    let s = Scenario::from_path(&a.scenario)?;
    let opts = PlotOptions {
        views,
        show,
        size,
        object,
        synergy_z: a.z,
        objective: a.objective,
    };
    let figure = graspkit::plot::figure::scenario_figure(&s, &opts)
        .with_context(|| format!("scenario {}", a.scenario.display()))?;
    let bytes = figure.render(format)?;
    std::fs::write(&a.out, bytes).with_context(|| format!("writing {}", a.out.display()))?;
    Ok(())
}

fn run_node(
    config: Option<PathBuf>,
    node_name: Option<String>,
    networks: Vec<std::net::IpAddr>,
    record: Option<PathBuf>,
) -> anyhow::Result<()> {
    use graspkit::io::node_config::NodeConfig;
    let cfg = match &config {
        Some(path) => NodeConfig::from_path(path)?,
        None => NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "built-in config/node.yaml")?,
    };
    let config_source = Some(match &config {
        Some(p) => (
            p.display().to_string(),
            std::fs::read_to_string(p).unwrap_or_default(),
        ),
        None => (
            "built-in config/node.yaml".to_string(),
            NodeConfig::DEFAULT_YAML.to_string(),
        ),
    });
    let domain_id = domain_id_from_env()?;
    let options = graspkit::node::RunOptions {
        node_name,
        domain_id,
        networks,
        record,
        config_source,
    };
    graspkit::node::run(&cfg, &options).with_context(|| match &config {
        Some(p) => format!("node with config {}", p.display()),
        None => "node with the built-in config".to_string(),
    })
}

/// The DDS domain: ROS_DOMAIN_ID, default 0 (ros2-client does not read it).
fn domain_id_from_env() -> anyhow::Result<u16> {
    Ok(match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .with_context(|| format!("ROS_DOMAIN_ID `{s}` is not a domain id (0..=232)"))?,
        _ => 0,
    })
}

fn run_replay(a: ReplayArgs) -> anyhow::Result<()> {
    use graspkit::io::node_config::NodeConfig;
    use graspkit::record::replay;
    use std::io::IsTerminal;
    // The config: --config, else the one recorded in the file, else the default.
    let (cfg, source) = match &a.config {
        Some(path) => (
            NodeConfig::from_path(path)?,
            (
                path.display().to_string(),
                std::fs::read_to_string(path).unwrap_or_default(),
            ),
        ),
        None => match replay::recorded_config(&a.input)? {
            Some((cfg, text)) => (cfg, ("recorded in the input".to_string(), text)),
            None => (
                NodeConfig::from_yaml(NodeConfig::DEFAULT_YAML, "built-in config/node.yaml")?,
                (
                    "built-in config/node.yaml".to_string(),
                    NodeConfig::DEFAULT_YAML.to_string(),
                ),
            ),
        },
    };
    if let Some(r) = a.rate {
        anyhow::ensure!(r.is_finite() && r > 0.0, "--rate {r}: must be positive");
    }
    // Publishing unpaced would overrun the subscribers: a keep-last writer replaces
    // samples its readers have not taken yet, so they would see an arbitrary subset.
    anyhow::ensure!(
        !(a.publish && a.fast),
        "--publish plays at the recorded timing scaled by --rate; --fast would flood the \
         subscribers (keep-last writers drop what readers have not taken). Use a high \
         --rate (for example --rate 20) instead"
    );
    let seconds = |name: &str, v: f64| {
        std::time::Duration::try_from_secs_f64(v)
            .ok()
            .with_context(|| format!("{name} {v}: not a usable number of seconds (0 or more)"))
    };
    let wait_timeout = seconds("--wait-timeout", a.wait_timeout)?;
    let delay = seconds("--delay", a.delay)?;
    let pipeline = cfg.build_pipeline()?;
    // Ctrl-C (or SIGTERM) stops the replay cleanly: `--out` is finished and the summary
    // printed; a second one exits at once.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || {
            if stop.swap(true, std::sync::atomic::Ordering::Relaxed) {
                std::process::exit(130);
            }
        })
        .context("cannot install the Ctrl-C handler")?;
    }
    let publisher = if a.publish {
        let options = graspkit::node::publish::PublishOptions {
            domain_id: domain_id_from_env()?,
            networks: a.networks.clone(),
            topic_prefix: a.topic_prefix.clone().unwrap_or_default(),
            clock: a.clock,
            node_name: None,
        };
        let p = graspkit::node::publish::ReplayPublisher::new(&cfg, &options)
            .context("--publish: cannot start the ROS 2 node")?;
        if a.wait_subscribers > 0 {
            let n = p
                .wait_for_subscribers(a.wait_subscribers, wait_timeout)
                .context("--wait-subscribers")?;
            eprintln!("[graspkit] replay: {n} subscriptions matched");
        }
        std::thread::sleep(delay);
        Some(p)
    } else {
        None
    };
    let options = replay::ReplayOptions {
        rate: if a.fast {
            None
        } else if a.publish {
            Some(a.rate.unwrap_or(1.0))
        } else {
            a.rate
        },
        out: a.out.clone(),
        config_source: Some(source.clone()),
        prefetch: if a.sequential { 0 } else { PREFETCH_DEPTH },
        stop: Some(stop),
    };
    // A progress bar on a terminal (a first pass counts the messages).
    let terminal = std::io::stderr().is_terminal();
    let bar = if terminal {
        let total = replay::count_messages(&a.input).unwrap_or(0);
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} messages {elapsed} ({per_sec})",
            )
            .expect("static template"),
        );
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut publisher = publisher;
    let summary = replay::replay_with(
        &a.input,
        &cfg,
        pipeline,
        &options,
        &mut |n| bar.set_position(n),
        publisher.as_mut().map(|p| p as &mut dyn replay::ReplayTap),
    )
    .with_context(|| format!("replay of {}", a.input.display()))?;
    bar.finish_and_clear();
    if let Some(p) = publisher {
        // Time for reliable subscribers to have the last messages repaired.
        p.finish(std::time::Duration::from_millis(500));
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary.to_json())?);
    } else {
        eprint!("{}", summary.report(&source.0));
    }
    Ok(())
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Analyze { scenario, pretty } => {
            let s = Scenario::from_path(&scenario)?;
            let report = graspkit::io::report::analyze(&s)
                .with_context(|| format!("scenario {}", scenario.display()))?;
            let text = if pretty {
                serde_json::to_string_pretty(&report)?
            } else {
                serde_json::to_string(&report)?
            };
            println!("{text}");
        }
        Command::Optimize {
            scenario,
            objective,
            particular,
            safety_angle,
            torsional_coefficient,
            pretty,
        } => {
            let s = Scenario::from_path(&scenario)?;
            let options = graspkit::io::optimize::OptimizeOptions {
                objective,
                particular,
                safety_angle,
                torsional_coefficient,
            };
            let report = graspkit::io::optimize::optimize(&s, &options)
                .with_context(|| format!("scenario {}", scenario.display()))?;
            let text = if pretty {
                serde_json::to_string_pretty(&report)?
            } else {
                serde_json::to_string(&report)?
            };
            println!("{text}");
        }
        Command::Bench {
            scenario,
            iterations,
        } => {
            let s = Scenario::from_path(&scenario)?;
            let report = graspkit::io::bench::bench(&s, iterations)
                .with_context(|| format!("scenario {}", scenario.display()))?;
            println!("{}", serde_json::to_string_pretty(&report)?);
        }
        Command::Node {
            config,
            node_name,
            networks,
            record,
        } => run_node(config, node_name, networks, record)?,
        Command::Replay(a) => run_replay(a)?,
        Command::Plan(a) => plan(a)?,
        Command::Plot(a) => plot(a)?,
        Command::MapSynergies(a) => map_synergies(a)?,
    }
    Ok(())
}

fn plan(a: PlanArgs) -> anyhow::Result<()> {
    use graspkit::planner::{Metric, PlannerSettings};
    let metric = Metric::parse(&a.metric).with_context(|| {
        format!(
            "unknown metric `{}` (min_singular_value, isotropy, ellipsoid_volume, dist_singular, uniformity, epsilon, force_margin)",
            a.metric
        )
    })?;
    let settings = PlannerSettings {
        samples: a.samples,
        seed: a.seed,
        metric,
        mu: a.mu,
        fmin: a.fmin,
        fmax: a.fmax,
        step: a.step,
        ..Default::default()
    };
    // A progress bar on a terminal; indicatif hides it when stderr is not one.
    let bar = indicatif::ProgressBar::new(a.samples as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} pregrasps {elapsed}")
            .expect("static template"),
    );
    // Check the figure's format before the (long) run.
    let figure_format = match &a.figure {
        Some(path) => Some(graspkit::plot::ImageFormat::from_path(path).map_err(|_| {
            anyhow::anyhow!(
                "--figure {}: the file name must end in .svg or .png",
                path.display()
            )
        })?),
        None => None,
    };
    let run = graspkit::io::plan::run_plan(&a.hand, &a.object, &settings, &|| bar.inc(1))?;
    bar.finish_and_clear();
    if let (Some(path), Some(format)) = (&a.figure, figure_format) {
        let best = run.plan.best().with_context(|| {
            format!(
                "--figure {}: no grasp was kept, nothing to draw",
                path.display()
            )
        })?;
        use graspkit::plot::View;
        let fig = graspkit::plot::plan_figure::plan_figure(
            &run.hand,
            &run.object,
            best,
            run.plan.metric,
            vec![View::Iso, View::Front, View::Top, View::Side],
        )?;
        let bytes = fig.render(format)?;
        std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))?;
    }
    let report = run.report;
    let text = serde_json::to_string_pretty(&report)?;
    match a.out {
        Some(path) => {
            std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?
        }
        None => println!("{text}"),
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("graspkit: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
