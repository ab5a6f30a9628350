<?xml version="1.0" encoding="utf-8"?>
<Level width="2">
  <Camera x="0" y="0" minWidth="20" maxWidth="25" />
  <Score highScore="0" />
  <Birds>
    <Bird type="BirdRed" />
    <Bird type="BirdRed" />
    <Bird type="BirdBlue" />
    <Bird type="BirdBlack" />
  </Birds>
  <Slingshot x="-8" y="-2.5" />
  <GameObjects>
    <Block type="RectFat" material="stone" x="1" y="-3.075" rotation="90" />
    <Block type="RectFat" material="stone" x="1" y="-2.225" rotation="90" />
    <Block type="RectFat" material="stone" x="1" y="-1.375" rotation="90" />
    <Block type="RectFat" material="stone" x="1" y="-0.525" rotation="90" />
    <Block type="RectSmall" material="ice" x="2.3" y="-3.075" rotation="90" />
    <Block type="RectSmall" material="ice" x="3.7" y="-3.075" rotation="90" />
    <Block type="RectMedium" material="ice" x="3" y="-2.54" rotation="0" />
    <Pig type="BasicSmall" material="" x="2.7" y="-3.265" rotation="0" />
    <Pig type="BasicSmall" material="" x="3.3" y="-3.265" rotation="0" />
    <Block type="RectFat" material="stone" x="4.5" y="-3.075" rotation="90" />
    <Block type="RectFat" material="stone" x="4.5" y="-2.225" rotation="90" />
    <Pig type="BasicMedium" material="" x="4.5" y="-1.41" rotation="0" />
  </GameObjects>
</Level>
