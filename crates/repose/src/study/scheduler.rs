//! Where a batch's runs run: on this machine, or as Slurm job arrays with these options. A leaf,
//! so that the study file, the local runner and the Slurm runner can name it without importing
//! one another.

/// How runs are submitted to Slurm.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    /// `--partition` (none: the cluster's default).
    pub partition: Option<String>,
    /// `--time` of each task, in Slurm's format (`MM`, `HH:MM:SS`, `D-HH:MM:SS`).
    pub time_limit: Option<String>,
    /// `--cpus-per-task`, also each run's `--threads`.
    pub cpus_per_run: usize,
    /// `--mem` of each task (`4G`, `500M`).
    pub memory: Option<String>,
    /// Further `sbatch` arguments, each one word (`--account=lab`, `--qos=short`).
    pub sbatch_args: Vec<String>,
    /// The most tasks of one batch running at once (the array's `%N`).
    pub max_running: Option<usize>,
    /// How many times a failed task is submitted again.
    pub retries: usize,
    /// Seconds between two looks at the queue.
    pub poll_interval: f64,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        SlurmOptions {
            partition: None,
            time_limit: None,
            cpus_per_run: 1,
            memory: None,
            sbatch_args: Vec::new(),
            max_running: None,
            retries: 2,
            poll_interval: 1.0,
        }
    }
}

/// Where a batch's runs run.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Scheduler {
    /// On this machine, `jobs` at a time.
    #[default]
    Local,
    /// As Slurm job arrays.
    Slurm(SlurmOptions),
}

/// The first control character of `value` (a line break, a carriage return, a tab, any other
/// character below U+0020, or DEL), if it has one. A job script is read line by line, by bash and
/// by sbatch for its `#SBATCH` lines: such a character in a value would end the line it is on
/// and start one of its own, so no value that holds one is written into a script.
pub fn control_character(value: &str) -> Option<char> {
    value.chars().find(|&c| c < ' ' || c == '\u{7f}')
}

/// `value` refused for a job script when it holds a control character: what is wrong, naming
/// the character, with the value escaped (and cut when long).
pub fn control_words(value: &str) -> Option<String> {
    let c = control_character(value)?;
    let name = match c {
        '\n' => "a line break (\\n)".to_string(),
        '\r' => "a carriage return (\\r)".to_string(),
        '\t' => "a tab (\\t)".to_string(),
        other => format!("the control character U+{:04X}", u32::from(other)),
    };
    let shown = repose_case::errors::excerpt(&value.escape_debug().to_string());
    Some(format!(
        "\"{shown}\" holds {name}; a value that goes into a Slurm job script must be one line of \
         printable text"
    ))
}
