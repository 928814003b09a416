//! The `rigblend` command-line tool. This is the only place that prints or exits.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

/// rigblend: glTF skeletal animation with dual-quaternion skinning, ScLERP blending and a
/// deterministic CPU/GPU renderer.
#[derive(Parser)]
#[command(name = "rigblend", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Convert rotations and rigid motions between formalisms.
    Convert(cli::convert::ConvertArgs),
    /// Describe a glTF file: scenes, nodes, skins, meshes, materials, clips.
    Info(cli::info::InfoArgs),
    /// Print the posed nodes (and optionally skinned vertices) of a glTF file as JSON.
    Pose(cli::pose::PoseArgs),
    /// Render frames of a glTF file to PNG, GIF or APNG.
    Render(cli::render::RenderArgs),
    /// Bake blended clips (with IK) into a new animation of a copy of a glTF file.
    Bake(cli::bake::BakeArgs),
    /// List GPU adapters and the features rigblend uses.
    GpuInfo(cli::gpu_info::GpuInfoArgs),
}

/// Mesa's Vulkan drivers print an alarming "`XDG_RUNTIME_DIR` is invalid" on every adapter
/// query when the variable is unset (typical headless and in containers). Give them a
/// private directory instead, before any thread exists.
fn provide_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let user = std::env::var("USER").unwrap_or_else(|_| "user".to_owned());
    let dir = std::env::temp_dir().join(format!("rigblend-runtime-{user}"));
    if std::fs::create_dir_all(&dir).is_err() {
        return;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
    }
    std::env::set_var("XDG_RUNTIME_DIR", dir);
}

fn main() -> ExitCode {
    provide_runtime_dir();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => return argument_error(&err),
    };
    let result = match cli.command {
        Command::Convert(args) => cli::convert::run(args),
        Command::Info(args) => cli::info::run(args),
        Command::Pose(args) => cli::pose::run(args),
        Command::Render(args) => cli::render::run(args),
        Command::Bake(args) => cli::bake::run(args),
        Command::GpuInfo(args) => cli::gpu_info::run(args),
    };
    match result {
        Ok(code) => code,
        // A closed stdout (`rigblend pose … | head`) ends the output, not in an error.
        Err(err) if is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            // One line: the chain of causes joined by ": ".
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}

/// Whether `err` comes from writing to a closed pipe.
fn is_broken_pipe(err: &anyhow::Error) -> bool {
    let broken = Some(std::io::ErrorKind::BrokenPipe);
    err.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .map(std::io::Error::kind)
            == broken
            || cause
                .downcast_ref::<serde_json::Error>()
                .and_then(serde_json::Error::io_error_kind)
                == broken
    })
}

/// Reports a command-line parse error. `--help` and `--version` print as clap renders them;
/// a real error becomes one line (clap's message without its usage block and hint, so the
/// one-line error rule of every subcommand also holds for bad flags) and exit status 2.
fn argument_error(err: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if !err.use_stderr() || err.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        // Help and version output, or help shown because nothing was given: clap knows best.
        err.exit();
    }
    let text = err.render().to_string();
    let message: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|line| !line.is_empty())
        .collect();
    eprintln!("{}", message.join(" "));
    ExitCode::from(2)
}
