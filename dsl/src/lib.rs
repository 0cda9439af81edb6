//! The `.scn` scenario language.
