//! The stage graph: a DAG of bound stages, its checks, the selection of a
//! run (`--until`, `--only`) and its drawings (`gesture graph`).

use std::collections::BTreeSet;

use crate::engine::stage::{Output, Stage};
use crate::error::PipelineError;

pub struct Graph {
    /// In a topological order: every stage after its upstream stages.
    stages: Vec<Box<dyn Stage>>,
}

/// Which stages a run covers.
#[derive(Debug, Clone, Default)]
pub struct Selection {
    /// Run this stage and its ancestors only.
    pub until: Option<String>,
    /// Run only this stage, on the upstream outputs as they are.
    pub only: Option<String>,
}

impl Graph {
    /// The graph of `stages`, which must have unique names and upstreams
    /// that are stages of the list, without cycles. The list's order is
    /// kept where the edges allow, so that runs follow the registry.
    pub fn new(stages: Vec<Box<dyn Stage>>) -> Result<Self, PipelineError> {
        let mut names = BTreeSet::new();
        for s in &stages {
            if !names.insert(s.name()) {
                return Err(PipelineError::Other(format!(
                    "stage {} is registered twice",
                    s.name()
                )));
            }
        }
        for s in &stages {
            for u in s.upstream() {
                let declared = stages.iter().find(|o| o.name() == u.name).ok_or_else(|| {
                    PipelineError::Other(format!(
                        "stage {} reads stage {}, which is not registered",
                        s.name(),
                        u.name
                    ))
                })?;
                if declared.output() != u.output {
                    return Err(PipelineError::Other(format!(
                        "stage {} expects {} from stage {}, which writes {}",
                        s.name(),
                        u.output.name(),
                        u.name,
                        declared.output().name()
                    )));
                }
            }
        }
        // Kahn's algorithm, taking the earliest ready stage of the list each time.
        let mut pending: Vec<Box<dyn Stage>> = stages;
        let mut placed: Vec<Box<dyn Stage>> = Vec::new();
        while !pending.is_empty() {
            let ready = pending.iter().position(|s| {
                s.upstream()
                    .iter()
                    .all(|u| placed.iter().any(|p| p.name() == u.name))
            });
            let Some(i) = ready else {
                let names: Vec<&str> = pending.iter().map(|s| s.name()).collect();
                return Err(PipelineError::Other(format!(
                    "the stage graph has a cycle through {}",
                    names.join(", ")
                )));
            };
            placed.push(pending.remove(i));
        }
        Ok(Graph { stages: placed })
    }

    pub fn stages(&self) -> impl Iterator<Item = &dyn Stage> {
        self.stages.iter().map(|s| s.as_ref())
    }

    pub fn get(&self, name: &str) -> Option<&dyn Stage> {
        self.stages().find(|s| s.name() == name)
    }

    pub fn names(&self) -> String {
        self.stages()
            .map(|s| s.name())
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn find(&self, name: &str) -> Result<&dyn Stage, PipelineError> {
        self.get(name).ok_or_else(|| PipelineError::UnknownStage {
            name: name.to_string(),
            known: self.names(),
        })
    }

    /// `name` and every stage it depends on, directly or not.
    pub fn ancestors(&self, name: &str) -> Result<BTreeSet<&'static str>, PipelineError> {
        let mut out = BTreeSet::new();
        let mut todo = vec![self.find(name)?];
        while let Some(s) = todo.pop() {
            if out.insert(s.name()) {
                for u in s.upstream() {
                    todo.push(self.find(u.name)?);
                }
            }
        }
        Ok(out)
    }

    /// The stages a run covers, in graph order.
    pub fn select(&self, sel: &Selection) -> Result<Vec<&dyn Stage>, PipelineError> {
        let keep: Option<BTreeSet<&str>> = match (&sel.only, &sel.until) {
            (Some(o), _) => Some(BTreeSet::from([self.find(o)?.name()])),
            (None, Some(u)) => Some(self.ancestors(u)?),
            (None, None) => None,
        };
        Ok(self
            .stages()
            .filter(|s| keep.as_ref().is_none_or(|k| k.contains(s.name())))
            .collect())
    }

    /// The graph as text: each stage, what it writes, what it reads.
    pub fn render_text(&self) -> String {
        let mut s = String::new();
        let width = self.stages().map(|s| s.name().len()).max().unwrap_or(0);
        let out_width = self
            .stages()
            .map(|s| describe(s.output()).len())
            .max()
            .unwrap_or(0);
        for st in self.stages() {
            let reads: Vec<String> = st
                .upstream()
                .iter()
                .map(|u| format!("{}.{}", u.name, u.output.name()))
                .collect();
            let from = if reads.is_empty() {
                "corpus files".to_string()
            } else {
                reads.join(", ")
            };
            s.push_str(&format!(
                "{:<width$}  {:<out_width$}  <- {from}\n",
                st.name(),
                describe(st.output())
            ));
        }
        s
    }

    /// The graph in Graphviz dot: stages as boxes, artifacts as folders.
    pub fn render_dot(&self) -> String {
        let mut s = String::from(
            "digraph gesture {\n  rankdir=LR;\n  node [fontname=\"Helvetica\"];\n  corpus [label=\"corpus files\", shape=cylinder];\n",
        );
        for st in self.stages() {
            let shape = match st.output() {
                Output::Table(_) => "box",
                Output::Artifact(_) => "folder",
            };
            s.push_str(&format!(
                "  {} [label=\"{}\\n{}\", shape={shape}];\n",
                st.name(),
                st.name(),
                describe(st.output())
            ));
            if st.upstream().is_empty() {
                s.push_str(&format!("  corpus -> {};\n", st.name()));
            }
            for u in st.upstream() {
                s.push_str(&format!("  {} -> {};\n", u.name, st.name()));
            }
        }
        s.push_str("}\n");
        s
    }
}

fn describe(o: Output) -> String {
    match o {
        Output::Table(t) => format!("table {}", t.name),
        Output::Artifact(a) => format!("artifact {}/", a.name),
    }
}
