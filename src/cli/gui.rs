//! `graspkit gui`: the browser GUI, served on 127.0.0.1 unless `--address` says
//! otherwise.
use anyhow::Context;
use graspkit::formats::scenario::Scenario;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Port to listen on (0: any free port; the address is printed).
    #[arg(long, default_value_t = 8080)]
    port: u16,
    /// Address to listen on: loopback unless asked (another address makes the
    /// GUI reachable from the network).
    #[arg(long, default_value = "127.0.0.1")]
    address: std::net::IpAddr,
    /// Start with this scenario's hand, joints, synergies and grasp.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Open the page in the default browser (xdg-open, open or start).
    #[arg(long)]
    open: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let scenario = match &a.scenario {
        Some(p) => Some(Scenario::from_path(p)?),
        None => None,
    };
    let gui = graspkit::gui::Gui::bind(graspkit::gui::GuiOptions {
        address: a.address,
        port: a.port,
        scenario,
    })
    .with_context(|| match &a.scenario {
        Some(p) => format!("gui (scenario {})", p.display()),
        None => "gui".into(),
    })?;
    let url = gui.url();
    if !gui.addr().ip().is_loopback() {
        eprintln!(
            "graspkit gui: warning: listening on {}, reachable from the network",
            gui.addr()
        );
    }
    println!("graspkit gui: serving {url}");
    if a.open {
        let opener = if cfg!(target_os = "macos") {
            "open"
        } else if cfg!(windows) {
            "explorer"
        } else {
            "xdg-open"
        };
        if let Err(e) = std::process::Command::new(opener).arg(&url).spawn() {
            eprintln!("graspkit gui: cannot open a browser ({opener}: {e}); open {url}");
        }
    }
    // Ctrl-C or SIGTERM: remove the uploaded files, then exit.
    let uploads = gui.upload_dir().to_path_buf();
    ctrlc::set_handler(move || {
        let _ = std::fs::remove_dir_all(&uploads);
        std::process::exit(130);
    })
    .context("cannot install the Ctrl-C handler")?;
    gui.serve();
    Ok(())
}
