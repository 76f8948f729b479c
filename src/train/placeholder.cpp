// placeholder: the train module lands with the solver issue
