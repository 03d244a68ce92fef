pub struct Plant;
