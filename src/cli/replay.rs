//! `graspkit replay`: a recording through the node's pipeline, offline; a summary,
//! `--out` results, `--publish` on ROS 2 topics.
use anyhow::Context;
use std::path::PathBuf;

/// Joint states analysed ahead by `replay` on its second thread.
const PREFETCH_DEPTH: usize = 192;

#[derive(clap::Args)]
pub struct Args {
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
    /// With --out: write a rosbag2 bag directory (as `ros2 bag record -o` does:
    /// OUT/metadata.yaml and OUT/<name>_0.mcap), which `ros2 bag info` and `ros2 bag
    /// play` take. The directory must not exist.
    #[arg(long, requires = "out")]
    rosbag2: bool,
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

/// Exit status of a replay that used nothing of its recording
/// ([`graspkit::replay::ReplaySummary::used_nothing`]).
pub const EXIT_USED_NOTHING: u8 = 3;

pub fn run(a: Args) -> anyhow::Result<std::process::ExitCode> {
    use graspkit::replay;
    use graspkit::ros::config::NodeConfig;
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
    // A `hand: robot_description` node recorded the URDF its hand was built from.
    let robot_description = if cfg.hand_from_robot_description() {
        let urdf = replay::recorded_robot_description(&a.input, &cfg)?.with_context(|| {
            format!(
                "hand: robot_description: {} holds no URDF (std_msgs/msg/String on {})",
                a.input.display(),
                cfg.robot_description_config().topic
            )
        })?;
        Some(urdf)
    } else {
        None
    };
    let pipeline = match &robot_description {
        Some(urdf) => cfg.build_pipeline_with_hand(cfg.robot_description_hand(urdf)?)?,
        None => cfg.build_pipeline()?,
    };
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
        let options = graspkit::replay::publish::PublishOptions {
            domain_id: super::domain_id_from_env()?,
            networks: a.networks.clone(),
            topic_prefix: a.topic_prefix.clone().unwrap_or_default(),
            clock: a.clock,
            node_name: None,
        };
        let p = graspkit::replay::publish::ReplayPublisher::new(&cfg, &options)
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
        out_rosbag2: a.rosbag2,
        config_source: Some(source.clone()),
        prefetch: if a.sequential { 0 } else { PREFETCH_DEPTH },
        stop: Some(stop),
        robot_description,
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
        // The warnings are in the JSON; stderr says them too.
        for w in summary.warnings() {
            eprintln!("[graspkit] replay: warning: {}", w.message);
        }
    } else {
        eprint!("{}", summary.report(&source.0));
    }
    Ok(if summary.used_nothing() {
        std::process::ExitCode::from(EXIT_USED_NOTHING)
    } else {
        std::process::ExitCode::SUCCESS
    })
}
