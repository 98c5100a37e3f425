//! The paper's real-robot results (Yuan et al., CoRL 2024), the reference column of every table.

/// One task of the paper's real-robot table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PaperRow {
    /// The flowbench task id.
    pub task: &'static str,
    /// The object as the paper's table names it.
    pub object: &'static str,
    /// The action as the paper's table names it.
    pub action: &'static str,
    pub successes: u32,
    pub trials: u32,
}

const fn row(task: &'static str, object: &'static str, action: &'static str, successes: u32) -> PaperRow {
    PaperRow { task, object, action, successes, trials: 10 }
}

/// The 18 tasks in the paper's table order, which every report follows.
pub const PAPER: [PaperRow; 18] = [
    row("mug-pickup", "Mug", "pickup", 10),
    row("mug-putdown", "Mug", "putdown", 9),
    row("toycar-pickup", "Toy Car", "pickup", 10),
    row("toycar-putdown", "Toy Car", "putdown", 10),
    row("toycar-push", "Toy Car", "push", 5),
    row("clothes-fold", "Clothes", "fold", 8),
    row("safe-open", "Safe", "open", 9),
    row("safe-close", "Safe", "close", 10),
    row("box-open", "Box", "open", 10),
    row("box-close", "Box", "close", 10),
    row("drawer-open-pull", "Drawer", "open (pull)", 4),
    row("drawer-open-grasp", "Drawer", "open (grasp)", 3),
    row("drawer-close", "Drawer", "close", 10),
    row("fridge-open-pull", "Refrigerator", "open (pull)", 7),
    row("fridge-open-grasp", "Refrigerator", "open (grasp)", 9),
    row("fridge-close", "Refrigerator", "close", 10),
    row("laptop-open", "Laptop", "open", 5),
    row("laptop-close", "Laptop", "close", 7),
];

/// The paper's row for a task id, if the paper has one.
pub fn paper_row(task: &str) -> Option<&'static PaperRow> {
    PAPER.iter().find(|r| r.task == task)
}

/// One variant of the paper's real-robot ablation of its training augmentations (successes of 10
/// on safe-open and drawer-close), named as `models/scaleflow` names its training variants.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AblationRow {
    pub variant: &'static str,
    pub what: &'static str,
    pub safe_open: u32,
    pub drawer_close: u32,
}

/// The tasks of the paper's ablation, in its column order.
pub const ABLATION_TASKS: [&str; 2] = ["safe-open", "drawer-close"];

/// The paper's ablation table (10 trials a cell), full model first.
pub const PAPER_ABLATION: [AblationRow; 4] = [
    AblationRow { variant: "full", what: "every augmentation", safe_open: 9, drawer_close: 10 },
    AblationRow { variant: "no-rebalance", what: "without scale rebalance", safe_open: 7, drawer_close: 8 },
    AblationRow { variant: "no-hma", what: "without hand-mask augmentation", safe_open: 8, drawer_close: 6 },
    AblationRow { variant: "no-qps", what: "without query-point sampling", safe_open: 5, drawer_close: 4 },
];

impl AblationRow {
    /// Successes of 10 on one of [`ABLATION_TASKS`].
    pub fn successes(&self, task: &str) -> Option<u32> {
        match task {
            "safe-open" => Some(self.safe_open),
            "drawer-close" => Some(self.drawer_close),
            _ => None,
        }
    }
}

/// The paper's position of a task in its table, so reports can sort by it.
pub fn paper_index(task: &str) -> Option<usize> {
    PAPER.iter().position(|r| r.task == task)
}

/// The paper's pooled total `(successes, trials)`: 146/180.
pub fn paper_total() -> (u32, u32) {
    PAPER.iter().fold((0, 0), |(s, n), r| (s + r.successes, n + r.trials))
}

/// The paper's `(successes, trials)` pooled over `tasks` when it has every one of them, else
/// `None`: a pooled figure is only set beside a run's over the same tasks.
pub fn paper_pooled<'a>(tasks: impl IntoIterator<Item = &'a str>) -> Option<(u32, u32)> {
    tasks.into_iter().try_fold((0, 0), |(s, n), t| paper_row(t).map(|r| (s + r.successes, n + r.trials)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn total_is_146_of_180() {
        assert_eq!(paper_total(), (146, 180));
        let (s, n) = paper_total();
        assert_eq!((100.0 * s as f64 / n as f64).round(), 81.0);
        // Every task has 10 trials, so the mean over tasks equals the pooled rate.
        let mean = PAPER.iter().map(|r| r.successes as f64 / r.trials as f64).sum::<f64>() / PAPER.len() as f64;
        assert!((mean - 146.0 / 180.0).abs() < 1e-12);
    }

    #[test]
    fn the_pooled_figure_is_over_the_tasks_asked_for() {
        assert_eq!(paper_pooled(PAPER.iter().map(|r| r.task)), Some(paper_total()));
        assert_eq!(paper_pooled(["safe-open", "drawer-close"]), Some((19, 20)));
        assert_eq!(paper_pooled(["safe-open", "kettle-pour"]), None);
    }

    #[test]
    fn ids_are_unique_and_in_order() {
        assert_eq!(PAPER[0].task, "mug-pickup");
        assert_eq!(PAPER[17].task, "laptop-close");
        for (i, r) in PAPER.iter().enumerate() {
            assert_eq!(paper_index(r.task), Some(i), "{} is duplicated", r.task);
            assert!(r.successes <= r.trials);
        }
        assert_eq!(paper_row("drawer-open-grasp").unwrap().successes, 3);
        assert_eq!(paper_row("fridge-open-pull").unwrap().action, "open (pull)");
        assert!(paper_row("nope").is_none());
    }
}
