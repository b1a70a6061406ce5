//! The crate's one numeric helper below every module: literals in the
//! float type, owned by `antislip-numeric`. (The configuration uses the
//! strategy families' configs, and the families use this; nothing here uses
//! either.)

pub(crate) use antislip_numeric::lit;
