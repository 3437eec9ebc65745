//! Control-set synthesis (paper §3, DESIGN.md §3): the support data of a reach set as a function
//! of a new control set ([`data`]), a builder for conic programs in Clarabel's form
//! ([`conic`]), the blocks the programs are made of ([`blocks`]) and one synthesis stage
//! ([`stage`]).

pub mod blocks;
pub mod conic;
pub mod data;
pub mod encounter;
pub mod stage;
pub mod two_stage;

pub use conic::{ConicProgram, SolveStatus};
pub use data::{support_data, SupportData};
pub use stage::{StageExport, StageOutcome, StageProblem};
