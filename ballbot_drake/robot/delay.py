"""The loop's delay: Drake's ``DiscreteTimeDelay`` on the drives' targets, a
whole number of plant steps (``truth.delay_steps``)."""

from pydrake.systems.primitives import DiscreteTimeDelay


def add_delay(builder, config, target):
    """``target`` (an output port of 3) ``config.truth.delay_steps`` plant steps
    late; ``target`` itself without a delay.  ``config``: the simulated robot's
    (its plant step)."""
    steps = config.truth.delay_steps
    if steps <= 0:
        return target
    delay = builder.AddNamedSystem("loop_delay", DiscreteTimeDelay(
        config.contact.time_step, steps, target.size()))
    builder.Connect(target, delay.get_input_port())
    return delay.get_output_port()
