# Placeholder: plant (pneumatic cylinder) default parameters.
# This file will be filled by the core developer and may be overwritten;
# it exists now so that setup.py's data_files install config/ to
# share/pneumatic_pwm_ctrl/config.
{}
