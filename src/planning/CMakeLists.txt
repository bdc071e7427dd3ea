naograsp_module(NAME planning PUBLIC_DEPS naograsp_core)
