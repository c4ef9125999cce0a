# cmake-format (pre-commit hook); the CMake files use 2-space indents and 120 columns.
format:
  line_width: 120
  tab_size: 2
  dangle_parens: false
markup:
  enable_markup: false
