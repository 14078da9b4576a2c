"""Hand–object contact sensing from the solver's exported contacts (exact pairs with forces)."""

import warp as wp


@wp.kernel(enable_backward=False)
def accumulate_hand_contacts_kernel(
    contact_count: wp.array[wp.int32],
    shape0: wp.array[wp.int32],
    shape1: wp.array[wp.int32],
    contact_force: wp.array[wp.spatial_vector],
    shape_world: wp.array[wp.int32],
    shape_hand_slot: wp.array[wp.int32],
    shape_is_object: wp.array[wp.int32],
    # output
    hand_force: wp.array2d[wp.vec3],
    hand_object_force: wp.array2d[wp.vec3],
    object_force: wp.array[wp.vec3],
):
    """Sum contact forces on each hand body (all contacts), on each hand body from the object, and on the object.

    ``contact_force`` is the force on shape0 [N]; shape1 receives its opposite.
    """
    i = wp.tid()
    if i >= contact_count[0]:
        return
    s0 = shape0[i]
    s1 = shape1[i]
    if s0 < 0 or s1 < 0:
        return
    f = wp.spatial_top(contact_force[i])
    w = shape_world[s0]
    if w < 0:
        w = shape_world[s1]
    if w < 0:
        return
    h0 = shape_hand_slot[s0]
    h1 = shape_hand_slot[s1]
    o0 = shape_is_object[s0]
    o1 = shape_is_object[s1]
    if h0 >= 0:
        wp.atomic_add(hand_force, w, h0, f)
        if o1 != 0:
            wp.atomic_add(hand_object_force, w, h0, f)
    if h1 >= 0:
        wp.atomic_add(hand_force, w, h1, -f)
        if o0 != 0:
            wp.atomic_add(hand_object_force, w, h1, -f)
    if o0 != 0:
        wp.atomic_add(object_force, w, f)
    if o1 != 0:
        wp.atomic_add(object_force, w, -f)
