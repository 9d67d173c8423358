"""The operator: who gives the robot its setpoints and mode requests (a scripted
timeline, the keyboard; the autonomy sits behind either, in the supervisor), seen by the
run loop through `at(t_s)`."""
