//! Independent numeric rigid-body dynamics (spatial RNEA / CRBA) from a parsed model, for verification and interpreted use.
