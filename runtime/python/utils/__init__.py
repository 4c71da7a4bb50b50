"""cap_options' `utils` package, as skill code imports it (`from utils.core_types import *`)."""
