"""Every outer-loop law, one module each; ``nmr_controllers.law_table`` names them."""
