//! What a planner proposes: the shield's input type, owned here so that the shield never
//! depends on the planner that produces it.

/// What one tier's reply became.
#[derive(Clone, Debug, PartialEq)]
pub enum Proposal<T> {
    /// A parsed action.
    Action(T),
    /// `<pass>`.
    Pass,
    /// Malformed or truncated (the raw text is kept by the planner for its trace note).
    Malformed,
}
