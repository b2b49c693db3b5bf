<?xml version="1.0" encoding="utf-8"?>
<mujoco model="prbcas_prb">
  <!-- prbcas PRB model: units length mm, force N, stiffness N*mm/rad, damping N*mm*s/rad, mass t (1000 kg, consistent with mm, N, s), time s, angles rad. qpos = prbcas phi; springref = phi0. Massless PRB: regularising inertia k*tau^2 about each joint, tau = 0.0001 s (statics exact). -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true" />
  <option timestep="0.0001" integrator="implicitfast" gravity="0.0 0.0 0.0" />
  <custom>
    <text name="prbcas_units" data="length=mm force=N moment=N*mm stiffness=N*mm/rad damping=N*mm*s/rad mass=t inertia=t*mm^2 angle=rad time=s gravity=mm/s^2" />
  </custom>
  <worldbody>
    <site name="base" pos="0 0 0" size="0.27" />
    <body name="link_1" pos="0.0 0.0 0.0" quat="0.9996875162757026 0.0 0.0 0.024997395914712325">
      <joint name="joint_1" type="hinge" axis="0.0 0.0 1.0" ref="0.04999999999999999" springref="0.04999999999999999" stiffness="66.40501096153962" damping="0.6640501096153962" />
      <inertial pos="1.35 0.0 0.0" mass="2.732716500474882e-07" diaginertia="1.6601252740384908e-07 1.6601252740384908e-07 1.6601252740384908e-07" />
      <geom name="segment_1" type="capsule" fromto="0.0 0.0 0.0 2.7 0.0 0.0" size="0.27" contype="0" conaffinity="0" group="1" rgba="0.2 0.45 0.8 1" />
      <body name="link_2" pos="2.7 0.0 0.0" quat="0.9987502603949663 0.0 0.0 0.04997916927067836">
        <joint name="joint_2" type="hinge" axis="0.0 0.0 1.0" ref="0.10000000000000006" springref="0.10000000000000006" stiffness="32.888741283184125" damping="0.32888741283184125" />
        <inertial pos="1.35 0.0 0.0" mass="1.3534461433409105e-07" diaginertia="8.222185320796032e-08 8.222185320796032e-08 8.222185320796032e-08" />
        <geom name="segment_2" type="capsule" fromto="0.0 0.0 0.0 2.7 0.0 0.0" size="0.27" contype="0" conaffinity="0" group="1" rgba="0.2 0.45 0.8 1" />
        <body name="link_3" pos="2.7 0.0 0.0" quat="0.9987502603949663 0.0 0.0 0.04997916927067833">
          <joint name="joint_3" type="hinge" axis="0.0 0.0 1.0" ref="0.1" springref="0.1" stiffness="32.887424282732056" damping="0.3288742428273206" />
          <inertial pos="1.3500000000000005 0.0 0.0" mass="1.3533919457914415e-07" diaginertia="8.221856070683013e-08 8.221856070683013e-08 8.221856070683013e-08" />
          <geom name="segment_3" type="capsule" fromto="0.0 0.0 0.0 2.700000000000001 0.0 0.0" size="0.27" contype="0" conaffinity="0" group="1" rgba="0.2 0.45 0.8 1" />
          <body name="link_4" pos="2.700000000000001 0.0 0.0" quat="0.9987502603949663 0.0 0.0 0.0499791692706784">
            <joint name="joint_4" type="hinge" axis="0.0 0.0 1.0" ref="0.10000000000000014" springref="0.10000000000000014" stiffness="32.88607872818809" damping="0.3288607872818809" />
            <inertial pos="1.3499999999999996 0.0 0.0" mass="1.3533365731764655e-07" diaginertia="8.221519682047024e-08 8.221519682047024e-08 8.221519682047024e-08" />
            <geom name="segment_4" type="capsule" fromto="0.0 0.0 0.0 2.6999999999999993 0.0 0.0" size="0.27" contype="0" conaffinity="0" group="1" rgba="0.2 0.45 0.8 1" />
            <body name="link_5" pos="2.6999999999999993 0.0 0.0" quat="0.9987502603949663 0.0 0.0 0.04997916927067829">
              <joint name="joint_5" type="hinge" axis="0.0 0.0 1.0" ref="0.09999999999999992" springref="0.09999999999999992" stiffness="32.88474305632807" damping="0.3288474305632807" />
              <inertial pos="1.3499999999999996 0.0 0.0" mass="1.3532816072562997e-07" diaginertia="8.221185764082017e-08 8.221185764082017e-08 8.221185764082017e-08" />
              <geom name="segment_5" type="capsule" fromto="0.0 0.0 0.0 2.6999999999999993 0.0 0.0" size="0.27" contype="0" conaffinity="0" group="1" rgba="0.2 0.45 0.8 1" />
              <body name="link_6" pos="2.6999999999999993 0.0 0.0" quat="0.9987502603949663 0.0 0.0 0.049979169270678345">
                <joint name="joint_6" type="hinge" axis="0.0 0.0 1.0" ref="0.10000000000000003" springref="0.10000000000000003" stiffness="32.88346658445588" damping="0.32883466584455884" />
                <inertial pos="1.3499999999999996 0.0 0.0" mass="1.3532290775496254e-07" diaginertia="8.22086664611397e-08 8.22086664611397e-08 8.22086664611397e-08" />
                <geom name="segment_6" type="capsule" fromto="0.0 0.0 0.0 2.6999999999999993 0.0 0.0" size="0.27" contype="0" conaffinity="0" group="1" rgba="0.2 0.45 0.8 1" />
                <body name="link_7" pos="2.6999999999999993 0.0 0.0" quat="0.9987502603949663 0.0 0.0 0.049979169270678483">
                  <joint name="joint_7" type="hinge" axis="0.0 0.0 1.0" ref="0.10000000000000031" springref="0.10000000000000031" stiffness="32.882307806307644" damping="0.3288230780630764" />
                  <inertial pos="1.3499999999999996 0.0 0.0" mass="1.3531813912060764e-07" diaginertia="8.22057695157691e-08 8.22057695157691e-08 8.22057695157691e-08" />
                  <geom name="segment_7" type="capsule" fromto="0.0 0.0 0.0 2.6999999999999993 0.0 0.0" size="0.27" contype="0" conaffinity="0" group="1" rgba="0.2 0.45 0.8 1" />
                  <body name="link_8" pos="2.6999999999999993 0.0 0.0" quat="0.9987502603949663 0.0 0.0 0.04997916927067815">
                    <joint name="joint_8" type="hinge" axis="0.0 0.0 1.0" ref="0.09999999999999964" springref="0.09999999999999964" stiffness="32.8813302680069" damping="0.328813302680069" />
                    <inertial pos="1.3499999999999996 0.0 0.0" mass="1.3531411632924654e-07" diaginertia="8.220332567001724e-08 8.220332567001724e-08 8.220332567001724e-08" />
                    <geom name="segment_8" type="capsule" fromto="0.0 0.0 0.0 2.6999999999999993 0.0 0.0" size="0.27" contype="0" conaffinity="0" group="1" rgba="0.2 0.45 0.8 1" />
                    <body name="link_9" pos="2.6999999999999993 0.0 0.0" quat="0.9987502603949663 0.0 0.0 0.049979169270678095">
                      <joint name="joint_9" type="hinge" axis="0.0 0.0 1.0" ref="0.09999999999999953" springref="0.09999999999999953" stiffness="32.88059597126743" damping="0.32880595971267434" />
                      <inertial pos="1.3499999999999996 0.0 0.0" mass="1.3531109453196484e-07" diaginertia="8.220148992816859e-08 8.220148992816859e-08 8.220148992816859e-08" />
                      <geom name="segment_9" type="capsule" fromto="0.0 0.0 0.0 2.6999999999999993 0.0 0.0" size="0.27" contype="0" conaffinity="0" group="1" rgba="0.2 0.45 0.8 1" />
                      <body name="link_10" pos="2.6999999999999993 0.0 0.0" quat="0.9987502603949663 0.0 0.0 0.049979169270678483">
                        <joint name="joint_10" type="hinge" axis="0.0 0.0 1.0" ref="0.10000000000000031" springref="0.10000000000000031" stiffness="32.88015711107653" damping="0.3288015711107653" />
                        <inertial pos="1.3500000000000014 0.0 0.0" mass="1.353092885229484e-07" diaginertia="8.220039277769132e-08 8.220039277769132e-08 8.220039277769132e-08" />
                        <geom name="segment_10" type="capsule" fromto="0.0 0.0 0.0 2.700000000000003 0.0 0.0" size="0.27" contype="0" conaffinity="0" group="1" rgba="0.2 0.45 0.8 1" />
                        <site name="tip" pos="2.700000000000003 0.0 0.0" quat="0.9996875162757026 0.0 0.0 0.024997395914712464" size="0.405" rgba="0.85 0.2 0.2 1" />
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
