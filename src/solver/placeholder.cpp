// placeholder: the solver module lands with the solver issue
