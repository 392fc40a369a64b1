//! What the CLI prints after a run, and the format's tables.

use gesture_pipeline::engine::runner;
use gesture_pipeline::engine::stage::Ctx;

use crate::EXIT_FAILED_SHARDS;

/// `gesture schema [TABLE] [--markdown]`.
pub fn print_schema(table: Option<String>, markdown: bool) -> anyhow::Result<()> {
    if markdown {
        print!("{}", gesture_schemas::tables_markdown());
        return Ok(());
    }
    match table {
        Some(name) => {
            let t = gesture_schemas::table(&name).ok_or_else(|| {
                let names: Vec<&str> = gesture_schemas::all_tables()
                    .iter()
                    .map(|t| t.name)
                    .collect();
                anyhow::anyhow!("unknown table '{name}'; tables: {}", names.join(", "))
            })?;
            print!("{}", gesture_schemas::table_markdown(t));
        }
        None => {
            for t in gesture_schemas::all_tables() {
                let draft = if t.status == gesture_schemas::TableStatus::Draft {
                    " (draft)"
                } else {
                    ""
                };
                println!(
                    "{:<15} v{}  {:<8} {}{draft}",
                    t.name, t.version, t.stage, t.grain
                );
            }
            println!(
                "\n`gesture schema TABLE` prints a table's columns; `gesture schema --markdown` the whole format."
            );
        }
    }
    Ok(())
}

pub fn print_run_summary(ctx: &Ctx<'_>, reports: &[runner::StageReport]) -> u8 {
    for r in reports {
        eprintln!("[{}] {}", r.stage, r.summary);
    }
    if reports.iter().all(|r| r.ran == 0 && r.removed == 0) {
        eprintln!("Nothing to do: every selected stage is up to date.");
    }
    let mut failed = 0;
    for r in reports {
        if r.issues.is_empty() {
            continue;
        }
        let count = |sev: &str| r.issues.iter().filter(|i| i.severity == sev).count();
        eprintln!(
            "[{}] {} failed, {} dropped, {} warnings: see {}",
            r.stage,
            count("error"),
            count("dropped"),
            count("warning"),
            ctx.build_dir.join(&r.stage).join("_failures").display()
        );
        for i in &r.issues {
            let item = i
                .item
                .as_deref()
                .map(|s| format!(" {s}"))
                .unwrap_or_default();
            eprintln!("  {:<7} {}{item}: {}", i.severity, i.shard, i.message);
        }
        failed += r.failed.len();
    }
    if failed > 0 {
        eprintln!("{failed} shard(s) failed; the other recordings are complete.");
        EXIT_FAILED_SHARDS
    } else {
        0
    }
}
