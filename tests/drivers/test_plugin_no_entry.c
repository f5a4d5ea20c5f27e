/* A shared library that is not a joint plugin: it exports no vdc_joint_plugin_v1. */
__attribute__((visibility("default"))) int not_a_joint_plugin(void) { return 1; }
