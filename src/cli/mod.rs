//! The commands of the `graspkit` binary, one file each: its arguments (`Args`, parsed
//! by clap in `main.rs`) and `run`, which calls the library and prints or writes the
//! answer. Errors are `anyhow` errors with context; `main` turns them into exit status 2.

pub mod analyze;
pub mod bench;
pub mod gui;
pub mod map_synergies;
pub mod node;
pub mod optimize;
pub mod plan;
pub mod plot;
pub mod replay;

/// The message of an error and its causes, joined by `: `, each cause once: a cause
/// whose text the message already holds (an error that prints its source, as
/// `cannot read F: No such file…` does) is not repeated.
pub fn error_message(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

/// Prints a JSON value on standard output, pretty or on one line.
fn print_json(value: &serde_json::Value, pretty: bool) -> anyhow::Result<()> {
    let text = if pretty {
        serde_json::to_string_pretty(value)?
    } else {
        serde_json::to_string(value)?
    };
    println!("{text}");
    Ok(())
}

/// The DDS domain: ROS_DOMAIN_ID, default 0 (ros2-client does not read it).
fn domain_id_from_env() -> anyhow::Result<u16> {
    use anyhow::Context;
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
